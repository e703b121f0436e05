"""docs/timeseries.md lists the label codes the columns really use."""

from pathlib import Path

from sim_worker.engine.columns import MODE_NAMES, PHASE_NAMES

DOC = (Path(__file__).resolve().parents[1] / "docs" / "timeseries.md").read_text()


def test_the_documented_label_codes_are_the_code_s() -> None:
    for label, names in (("phase", PHASE_NAMES), ("mode", MODE_NAMES)):
        listed = ", ".join(f"{i} `{n}`" for i, n in enumerate(names))
        assert f"- `{label}`: {listed}\n" in DOC, label
