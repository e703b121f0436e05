"""The step-response check depends on its seed alone, not on when the run loop happens to poll its stop."""

import numpy as np
import pytest

import sim_worker.engine.validate as validate
from sim_worker.analysis.step_response import step_metrics_from


def test_figures_do_not_depend_on_when_the_run_is_stopped(monkeypatch: pytest.MonkeyPatch) -> None:
    prompt = validate.step_response_run()
    # a loaded machine polls `should_stop` late: here never, so the run flies on to the mission's time limit
    monkeypatch.setattr(validate._StepLink, "done", lambda self: False)
    late = validate.step_response_run()
    assert late["t_step_s"] == prompt["t_step_s"]
    np.testing.assert_array_equal(late["t_s"], prompt["t_s"])
    np.testing.assert_array_equal(late["y"], prompt["y"])
    assert prompt["t_s"][-1] <= prompt["t_step_s"] + 250.0 < prompt["t_s"][-1] + 0.1
    m = step_metrics_from(late)
    assert m.settling_time_s is not None and abs(m.steady_state_error) < 1.0
