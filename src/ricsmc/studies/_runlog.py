"""The run phase's log (``run.log``, one timestamped line per event), its context record, and the line an
interrupted study leaves there."""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from ..report.inputs import PLAN_FILE, LogError, StudyPlan
from ..scenario import Scenario

R = TypeVar("R")


class RunLog:
    """Append-only text log, one timestamped line per event, flushed at once."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)

    def __call__(self, msg: str) -> None:
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(f"{stamp}  {msg}\n")


@dataclass(frozen=True)
class RunContext:
    """What every step of the run phase needs: the folders, the plan and its scenarios (resolved name ->
    scaled scenario), whether files present are reused, the ensembles' workers, the detailed logs' decimation,
    the run log and the caller's progress hook."""

    out: Path
    log_dir: Path
    plan: StudyPlan
    plan_file: Path
    scenarios: Mapping[str, Scenario]
    resume: bool
    workers: int | None
    log_every: int
    log: RunLog
    notify: Callable[[str], Any]

    def event(self, msg: str) -> None:
        """An event for both the run log and the progress hook."""
        self.log(msg)
        self.notify(msg)


def _interrupted(out: Path) -> None:
    """The ``run.log`` line of an interrupted study: what is finished and kept, and how to resume."""
    root = out / "logs"
    try:
        plan = StudyPlan.from_file(root / PLAN_FILE)
    except LogError:  # interrupted before the plan was written
        RunLog(out / "run.log")("study interrupted before its plan was written; nothing to resume")
        return
    runs = sum((root / r.log).is_file() for r in plan.runs)
    ens = sum((root / e.table).is_file() for e in plan.ensembles)
    RunLog(out / "run.log")(
        f"study interrupted: {runs} of {len(plan.runs)} logged runs and {ens} of {len(plan.ensembles)} ensembles "
        "are finished and kept under logs/; the same command resumes from them"
    )


def _says_when_interrupted(fn: Callable[..., R]) -> Callable[..., R]:
    """``fn(out_dir, ...)`` that, on Ctrl-C, writes :func:`_interrupted`'s line to ``run.log``, then re-raises."""

    @functools.wraps(fn)
    def wrapped(out_dir: str | Path, *args: Any, **kwargs: Any) -> R:
        try:
            return fn(out_dir, *args, **kwargs)
        except KeyboardInterrupt:
            _interrupted(Path(out_dir))
            raise

    return wrapped
