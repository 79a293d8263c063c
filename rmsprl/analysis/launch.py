"""Launching the runs a figure or table needs: one Hydra multirun per case, in a subprocess.

The runs are started as ``python -m rmsprl -m …``, never imported, so the analysis loads no
training code. They write where single runs write (:func:`rmsprl.rundir.layout.run_directory`):
finished runs are skipped, unfinished ones resume.
"""

from __future__ import annotations

import logging
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from rmsprl.analysis.runs import find_runs
from rmsprl.rundir.layout import MISSING

log = logging.getLogger(__name__)


def run_command(
    case: str,
    teachers: Sequence[str],
    seeds: Sequence[int],
    budget: str,
    runs_root: Path,
    overrides: Sequence[str] = (),
    hydra_args: Sequence[str] = (),
) -> list[str]:
    """The multirun of every (teacher, seed) of ``case`` into ``runs_root``."""
    return [
        sys.executable,
        "-m",
        "rmsprl",
        "-m",
        f"case={case}",
        f"teacher={','.join(teachers)}",
        f"seed={','.join(str(s) for s in seeds)}",
        f"budget={budget}",
        "runner.progress_bar=false",
        f"hydra.sweep.dir={runs_root}",
        *overrides,
        *hydra_args,
    ]


def launch_runs(
    cases: Sequence[str],
    teachers: Sequence[str],
    budget: str,
    seeds: Sequence[int],
    runs_root: Path,
    overrides: Sequence[str] = (),
    hydra_args: Sequence[str] = (),
) -> None:
    """Run every unfinished (case, teacher, seed): one multirun per case, of the teachers that
    have an unfinished seed; a case whose runs all finished is skipped.

    Teachers with a started run go first (they resume from their checkpoints), then the others,
    each part in ``teachers`` order: a launcher that runs a few jobs at a time (seed groups,
    joblib) finishes what a stopped session had started before it starts anything new."""
    for case in cases:
        todo = find_runs(runs_root, case, teachers, budget, seeds, overrides)
        if all(r.finished for r in todo):
            log.info("%s: all %d runs finished, reusing them", case, len(todo))
            continue
        unfinished = [r for r in todo if not r.finished]
        started = {r.teacher for r in unfinished if r.status != MISSING}
        pending = sorted(
            {r.teacher for r in unfinished}, key=lambda t: (t not in started, teachers.index(t))
        )
        command = run_command(case, pending, seeds, budget, runs_root, overrides, hydra_args)
        log.info(
            "%s: %d of %d runs to do: %s",
            case,
            len(unfinished),
            len(todo),
            " ".join(command[2:]),
        )
        # A failed job does not stop the others; what finished is reported afterwards.
        subprocess.run(command, check=False)
