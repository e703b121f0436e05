"""What a worker does with a diagnoser job: export the campaigns' runs from the database into the CLI's
campaign folders, then the core's `train` or `evaluate`, with the progress and the outcome in the row.

The job state lives in the `diagnosers` row (docs/diagnosis.md §7); each progress step is its own short
transaction, so the API shows it while the job runs.
"""

import logging
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from backend.campaigns.models import Campaign
from backend.core.db import session_scope
from backend.diagnosers import service
from backend.runs.export import write_campaign_folder
from sim_worker import __version__
from sim_worker.diagnosis.evaluate import evaluate
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.train import train
from sim_worker.pipeline import error_text

log = logging.getLogger("uavsim.worker")
EXPORT_SHARE = 0.3  # of a training's progress: the export; the core's training takes the rest but the store
PROGRESS_EVERY_S = 0.5  # at most this often a progress write (the last step is always written)


class JobGone(Exception):
    """The job's row was deleted or given to another task meanwhile: stop quietly."""


def _export(campaign_ids: list[int], root: Path, report: Callable[[str, float], None]) -> list[Path]:
    """One CLI campaign folder per campaign, reporting the share of runs written."""
    folders = []
    for i, cid in enumerate(campaign_ids):

        def part(key: str, f: float, i: int = i) -> None:
            report(f"exporting {key}", (i + f) / len(campaign_ids))

        with session_scope() as s:
            campaign = s.get(Campaign, cid)
            if campaign is None:
                raise ValueError(f"campaign {cid} was deleted")
            folders.append(
                write_campaign_folder(
                    session=s,
                    campaign_id=cid,
                    spec=dict(campaign.spec),
                    out=root / f"campaign-{cid}",
                    progress=part,
                )
            )
    return folders


def _reporter(write: Callable[[float, str], bool]) -> Callable[[str, float], None]:
    """A progress callback writing at most every `PROGRESS_EVERY_S` (and always at 1), raising `JobGone`."""
    last = [0.0]

    def report(stage: str, fraction: float) -> None:
        now = time.monotonic()
        if fraction < 1.0 and now - last[0] < PROGRESS_EVERY_S:
            return
        last[0] = now
        if not write(fraction, stage):
            raise JobGone

    return report


def execute_training(*, diagnoser_id: int, task_id: str) -> str:
    """Train diagnoser `diagnoser_id` for task `task_id` and store it; the row's status at the end."""
    with session_scope() as s:
        verdict = service.claim_training(session=s, diagnoser_id=diagnoser_id, task_id=task_id)
        if verdict != "go":
            return verdict
        name, campaign_ids = service.training_job(session=s, diagnoser_id=diagnoser_id)

    def write(progress: float, stage: str) -> bool:
        with session_scope() as s:
            return service.set_progress(
                session=s, diagnoser_id=diagnoser_id, task_id=task_id, progress=progress, stage=stage
            )

    report = _reporter(write)
    try:
        with tempfile.TemporaryDirectory(prefix="uavsim-train-") as tmp:
            folders = _export(campaign_ids, Path(tmp), lambda st, f: report(st, EXPORT_SHARE * f))
            diagnoser = train(
                folders, name=name, progress=lambda st, f: report(st, EXPORT_SHARE + (0.95 - EXPORT_SHARE) * f)
            )
        # the platform's campaign ids, not the temporary folders' names
        diagnoser.meta.update(campaigns=campaign_ids, uavsim_version=__version__)
        with session_scope() as s:
            return service.finish_training(
                session=s,
                diagnoser_id=diagnoser_id,
                task_id=task_id,
                data=diagnoser.to_bytes(),
                training=diagnoser.meta,
            )
    except JobGone:
        return "gone"
    except Exception as exc:  # the training failed: say why in the row, the worker carries on
        log.exception("training diagnoser %s failed", diagnoser_id)
        with session_scope() as s:
            return service.fail_training(session=s, diagnoser_id=diagnoser_id, task_id=task_id, error=error_text(exc))


def execute_evaluation(*, diagnoser_id: int, task_id: str) -> str:
    """Evaluate diagnoser `diagnoser_id` on the campaign its row names; the evaluation's status at the end."""
    with session_scope() as s:
        verdict, campaign_id, data = service.claim_evaluation(session=s, diagnoser_id=diagnoser_id, task_id=task_id)
    if verdict != "go" or campaign_id is None or data is None:
        return verdict

    def write(progress: float, stage: str) -> bool:
        with session_scope() as s:
            return service.set_eval_progress(session=s, diagnoser_id=diagnoser_id, task_id=task_id, progress=progress)

    report = _reporter(write)
    try:
        diagnoser = Diagnoser.from_bytes(data, source=f"diagnoser {diagnoser_id}")
        with tempfile.TemporaryDirectory(prefix="uavsim-evaluate-") as tmp:
            (folder,) = _export([campaign_id], Path(tmp), lambda st, f: report(st, EXPORT_SHARE * f))
            metrics = evaluate(folder, diagnoser, progress=lambda st, f: report(st, EXPORT_SHARE + 0.65 * f))
        metrics["campaign"] = campaign_id  # the core names the folder, a temporary path here
        with session_scope() as s:
            return service.finish_evaluation(
                session=s, diagnoser_id=diagnoser_id, task_id=task_id, campaign_id=campaign_id, metrics=metrics
            )
    except JobGone:
        return "gone"
    except Exception as exc:
        log.exception("evaluating diagnoser %s failed", diagnoser_id)
        with session_scope() as s:
            return service.fail_evaluation(session=s, diagnoser_id=diagnoser_id, task_id=task_id, error=error_text(exc))
