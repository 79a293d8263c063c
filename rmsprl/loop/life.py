"""One run directory's life, whichever driver trains it: plan, prepare, checkpoints, the final
files and the marker, and a failed write as one line.

Both drivers (:class:`~rmsprl.loop.runner.CurriculumRunner`, one seed inside SB3's ``learn``,
and :class:`~rmsprl.loop.seed_group.SeedGroupRunner`, the seeds of a setting in lockstep) hold
one :class:`RunLife` per seed and call it at the same points of their loops, so a run
directory is written the same way by either; what differs is only how the learner saves its
part (a callable each driver passes).
"""

from __future__ import annotations

import contextlib
import json
import logging
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rmsprl import limits
from rmsprl.errors import ConfigError, RunError
from rmsprl.rundir import atomic, layout
from rmsprl.rundir.checkpoint import latest_checkpoint, write_checkpoint
from rmsprl.rundir.layout import MetricsWriter
from rmsprl.rundir.planning import FINISHED, StartPlan, plan_start, prepare

log = logging.getLogger(__name__)


def check_schedule(n_step: int, iterations: int, eval_every: int, keep_checkpoints: int) -> None:
    """The loop's settings, each an integer in its range; raises ConfigError naming the field."""
    for name, value in (
        ("n_step", n_step),
        ("iterations", iterations),
        ("eval_every", eval_every),
        ("keep_checkpoints", keep_checkpoints),
    ):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ConfigError(name, f"must be an integer >= 1, got {value!r}")
    for name, value, limit in (
        ("n_step", n_step, limits.MAX_N_STEP),
        ("iterations", iterations, limits.MAX_ITERATIONS),
        ("keep_checkpoints", keep_checkpoints, limits.MAX_KEEP_CHECKPOINTS),
    ):
        if value > limit:
            raise ConfigError(name, f"must be an integer <= {limit}, got {value!r}")
    if n_step * iterations > limits.MAX_ENV_STEPS:
        raise ConfigError(
            "n_step",
            f"n_step x iterations must be <= {limits.MAX_ENV_STEPS} env steps, got "
            f"{n_step} x {iterations} = {n_step * iterations}",
        )


@contextlib.contextmanager
def write_errors(
    run_dir: Path, when: Callable[[], str], path: Path | None = None
) -> Iterator[None]:
    """Turn a failed write (full disk, read-only directory) into one clear RunError: an
    :class:`atomic.WriteError` names its file; any other OS error is one of ``path``'s. The
    message says ``when()`` (``at iteration 7``) and what survives in ``run_dir``."""
    try:
        yield
    except OSError as err:
        if not isinstance(err, atomic.WriteError) and path is None:
            raise
        where = err.path if isinstance(err, atomic.WriteError) else path
        last = latest_checkpoint(run_dir)
        kept = (
            f"the last complete checkpoint, {last.name}, is intact" if last else "no checkpoint yet"
        )
        raise RunError(
            f"cannot write {where} ({err.strerror or err}) {when()}; {kept}: make room or fix "
            "permissions, then rerun the same command to resume"
        ) from None


class RunLife:
    """The run directory ``output_dir`` of a run of ``run_config``, ``iterations`` long.

    ``when()`` says, in a failed write's message, where the run was (``at iteration 7``).
    """

    def __init__(
        self,
        output_dir: Path,
        run_config: dict[str, Any],
        iterations: int,
        keep_checkpoints: int,
        when: Callable[[], str],
    ) -> None:
        self.output_dir = Path(output_dir)
        self.run_config = run_config
        self.iterations = iterations
        self.keep_checkpoints = keep_checkpoints
        self.when = when

    def plan(self) -> StartPlan:
        """What the start will do (fresh, resume, finished), deciding by reading only; raises
        a one-line ConfigError (CheckpointError) when the start must be refused."""
        return plan_start(self.output_dir, self.run_config, self.iterations)

    def prepare(self, plan: StartPlan) -> list[dict[str, Any]] | None:
        """Make the directory ready for ``plan``; the rows of a run ``plan`` found finished
        (nothing more to do), else None."""
        self.output_dir.mkdir(parents=True, exist_ok=True)
        with self.write_errors(self.output_dir):
            prepare(self.output_dir, plan, self.run_config, self.iterations)
        if plan.kind != FINISHED:
            return None
        log.info("%s already holds this finished run; nothing to do", self.output_dir)
        return layout.read_rows(self.output_dir / layout.METRICS_FILE)

    def metrics(self, columns: list[str], rows: list[dict[str, Any]]) -> MetricsWriter:
        """``metrics.csv``'s writer, holding ``rows`` (a resumed run's, from its checkpoint)."""
        return MetricsWriter(self.output_dir / layout.METRICS_FILE, columns, rows)

    def checkpoint(
        self, iteration: int, learner: Any, state: dict[str, Any], keep: int | None = None
    ) -> Path:
        """A checkpoint of iteration ``iteration`` (``learner``'s ``save`` and
        ``save_replay_buffer``, and the pickled ``state``), keeping the newest ``keep``
        (default ``keep_checkpoints``)."""
        with atomic.writing(self.output_dir / layout.CHECKPOINTS_DIR):
            return write_checkpoint(
                self.output_dir,
                iteration,
                learner,
                state,
                self.run_config,
                keep=self.keep_checkpoints if keep is None else keep,
            )

    def finish(
        self,
        metrics: MetricsWriter,
        rows: list[dict[str, Any]],
        save_policy: Callable[[Path], None],
        teacher_state: dict[str, Any],
        final_checkpoint: Callable[[], Path],
    ) -> None:
        """The final files, each atomically (``metrics.csv`` rewritten, ``save_policy(path)``
        writing ``policy.zip``, ``teacher.json``), the final checkpoint (the only one that
        stays: a larger ``runner.iterations`` continues from it), then the marker that makes
        the run finished. A kill or a full disk before the marker leaves an unfinished run
        that resumes from its last checkpoint; after it, a finished one."""
        metrics.rewrite(rows)
        policy = self.output_dir / layout.POLICY_FILE
        with atomic.writing(policy), atomic.replacing(policy) as tmp:
            save_policy(tmp)
        teacher = self.output_dir / layout.TEACHER_FILE
        with atomic.writing(teacher):
            atomic.write_text(teacher, json.dumps(teacher_state, indent=1))
        final_checkpoint()
        with atomic.writing(self.output_dir / layout.MARKER_FILE):
            layout.write_marker(self.output_dir, self.iterations, self.run_config)

    def write_errors(self, path: Path | None = None) -> contextlib.AbstractContextManager:
        """:func:`write_errors` for this run directory."""
        return write_errors(self.output_dir, self.when, path)
