"""The curriculum loop inside SB3's ``learn``: callbacks, and what is done with each row.

:class:`IterationCallback` ends an iteration (:class:`rmsprl.loop.curriculum.CurriculumIteration`)
every ``n_step`` env steps, exactly, and hands its row to each row writer in turn: the
metrics file (:class:`rmsprl.rundir.layout.MetricsWriter`), SB3's logger (:class:`LoggerScalars`,
TensorBoard), the log line (:class:`IterationLog`) and :class:`CheckpointAtRolloutStart`, which
saves the run at the start of SB3's next rollout, the first point after a boundary where SB3's
state is whole (the pending transitions stored and trained on, at most ``train_freq - 1`` steps
later). :class:`ProgressBarCallback` moves a progress bar.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import HParam, Logger
from tqdm import tqdm

from rmsprl.loop.curriculum import CurriculumIteration
from rmsprl.targets import HYDRA_KEYS

log = logging.getLogger(__name__)

# A KL to the target below this: the curriculum sits on the target (the teachers floor the KL
# at 1e-8 when they divide by it).
ON_TARGET_KL = 1e-6

RowWriter = Callable[[dict[str, Any]], None]


class IterationCallback(BaseCallback):
    """Ends an iteration every ``n_step`` env steps (one modulo per env step) and gives its row
    to each of ``writers``, in order."""

    def __init__(
        self, curriculum: CurriculumIteration, n_step: int, writers: Sequence[RowWriter]
    ) -> None:
        super().__init__()
        self.curriculum = curriculum
        self.n_step = n_step
        self.writers = list(writers)

    def _on_step(self) -> bool:
        if self.num_timesteps % self.n_step == 0:
            row = self.curriculum.end(self.num_timesteps, self.model)
            for write in self.writers:
                write(row)
        return True


class CheckpointAtRolloutStart(BaseCallback):
    """Calls ``save`` at the first rollout start after an iteration's row, but the last's (the
    final files replace the checkpoints then)."""

    def __init__(self, save: Callable[[], object], iterations: int) -> None:
        super().__init__()
        self.save = save
        self.iterations = iterations
        self.due = False

    def write(self, row: dict[str, Any]) -> None:
        self.due = row["iteration"] < self.iterations

    def _on_rollout_start(self) -> None:
        if self.due:
            self.due = False
            self.save()

    def _on_step(self) -> bool:
        return True


class ProgressBarCallback(BaseCallback):
    """Moves ``bar`` (a tqdm bar counting env steps) in steps of ``every`` env steps."""

    def __init__(self, bar: tqdm, every: int = 256) -> None:
        super().__init__()
        self.bar = bar
        self.every = every
        # Counted here: a disabled bar (progress_bar=false) keeps its own count at 0.
        self._shown = bar.n

    def _on_step(self) -> bool:
        if self.num_timesteps - self._shown >= self.every:
            self.bar.update(self.num_timesteps - self._shown)
            self._shown = self.num_timesteps
        return True


class LoggerScalars:
    """Each row's finite numbers as ``curriculum/<column>`` scalars of SB3's logger, dumped at
    the row's env step (TensorBoard's x axis)."""

    def __init__(self, logger: Logger) -> None:
        self.logger = logger

    def write(self, row: dict[str, Any]) -> None:
        for key, value in row.items():
            if key != "iteration" and isinstance(value, int | float) and math.isfinite(value):
                self.logger.record(f"curriculum/{key}", value)
        self.logger.dump(step=row["env_steps"])


# The final numbers a run's TensorBoard hparams entry shows, as its curriculum/ scalars.
HPARAM_METRICS = ("eval_success", "eval_return", "train_return", "kl_to_target")


# The parts of a run's config that are its own: what was instantiated for it. ``case`` holds
# every method's and budget's numbers (the run's own reach these groups resolved), ``protocol``
# the choices the teacher's values resolve.
OWN_GROUPS = ("teacher", "learner", "runner", "env", "evaluation", "mapping", "seed")


def write_hparams(
    logger: Logger,
    run_config: dict[str, Any],
    rows: Sequence[dict],
    labels: dict[str, str] | None = None,
) -> None:
    """The run's labels (method, case, budget, protocol), its own hyperparameters (every
    scalar of the groups it instantiated, flattened: ``teacher.zeta``, lists as text) and its
    final numbers as a TensorBoard hparams entry, so that the runs of a sweep compare, and
    filter by method, in TensorBoard's HPARAMS view (``tensorboard --logdir multirun/<sweep>``)."""
    final: dict[str, float] = {}
    for row in reversed(rows):  # each metric's last finite value
        for name in HPARAM_METRICS:
            value = row.get(name)
            if name not in final and isinstance(value, int | float) and math.isfinite(value):
                final[name] = float(value)
    if not final:
        return
    own = {group: run_config[group] for group in OWN_GROUPS if group in run_config}
    hparams: dict[str, bool | str | float] = dict(labels or {})
    hparams.update(
        (k, v) for k, v in _flat_scalars(own).items() if k.rsplit(".", 1)[-1] not in HYDRA_KEYS
    )
    logger.record(
        "hparams",
        HParam(hparams, {f"curriculum/{k}": v for k, v in final.items()}),
        exclude=("stdout", "log", "json", "csv"),
    )
    logger.dump(step=int(rows[-1]["env_steps"]))


def _flat_scalars(node: Any, prefix: str = "") -> dict[str, bool | str | float]:
    if isinstance(node, dict):
        out: dict[str, bool | str | float] = {}
        for key, value in node.items():
            out.update(_flat_scalars(value, f"{prefix}{key}."))
        return out
    key = prefix[:-1]
    if node is None or isinstance(node, list | tuple):
        return {key: str(node)}
    return {key: node if isinstance(node, bool | str | int | float) else str(node)}


class IterationLog:
    """One log line per iteration: the distribution, the training and the evaluation numbers."""

    def __init__(self, context_dim: int, iterations: int) -> None:
        self.context_dim = context_dim
        self.iterations = iterations

    def write(self, row: dict[str, Any]) -> None:
        log.info(self.line(row))

    @staticmethod
    def _alpha(row: dict[str, Any]) -> str:
        """α, or that the curriculum sits on its target: α = ζ·J / KL(ρ‖μ) grows without bound as
        the KL reaches 0 (1e+08 and more), where only ζ·J, the objective's share, still says
        anything."""
        if row.get("kl_to_target", math.inf) < ON_TARGET_KL:
            return "α n/a (on the target)"
        return f"α {row['alpha']:.3g}"

    def line(self, row: dict[str, Any]) -> str:
        mean = ", ".join(f"{row[f'teacher_mean_{i}']:.2f}" for i in range(self.context_dim))
        std = ", ".join(f"{row[f'teacher_std_{i}']:.2f}" for i in range(self.context_dim))
        parts = [
            f"iter {row['iteration']:>4}/{self.iterations}",
            f"steps {row['env_steps']}",
            f"mean ({mean}) std ({std})",
        ]
        if "kl_to_target" in row:  # teachers without a target distribution have no KL
            parts.append(f"KL→target {_kl(row['kl_to_target'])}")
        parts.append(f"train return {row['train_return']:.3g} ({row['n_episodes']} ep)")
        if "alpha" in row:
            parts.append(self._alpha(row) + ("" if row.get("update_ok") else " (update failed)"))
        if "eval_success" in row:
            parts.append(f"eval success {row['eval_success']:.2f} return {row['eval_return']:.3g}")
        return " | ".join(parts)


def _kl(kl: float) -> str:
    """The KL to the target as a reader takes it: 0 once the curriculum sits on the target (the
    optimiser's 1e-12s are rounding, not distance)."""
    return "0" if kl < ON_TARGET_KL else f"{kl:.3g}"


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def run_summary(rows: Sequence[dict[str, Any]], output_dir: Any, context_dim: int) -> str:
    """The paragraph a finished run ends with: what moved, how it did, where its files are and
    what to try next."""
    if not rows:
        return f"Finished with no iteration; files in {output_dir}."
    first, last = rows[0], rows[-1]

    def mean(row: dict[str, Any]) -> str:
        return "(" + ", ".join(f"{row[f'teacher_mean_{i}']:.2f}" for i in range(context_dim)) + ")"

    moved = f"the context distribution's mean went from {mean(first)} to {mean(last)}"
    if "kl_to_target" in last:
        kl = (_kl(first["kl_to_target"]), _kl(last["kl_to_target"]))
        moved += f", its KL to the target from {kl[0]} to {kl[1]}"
    finals = ""
    if math.isfinite(last.get("eval_success", math.nan)):
        finals = (
            f"; the final evaluation: success {last['eval_success']:.0%}, discounted return "
            f"{last['eval_return']:.3g}"
        )
    return (
        f"Finished: {_plural(int(last['iteration']), 'iteration')}, "
        f"{_plural(int(last['env_steps']), 'env step')}; {moved}{finals}. "
        f"Files in {output_dir}: metrics.csv (a row per iteration), policy.zip, teacher.json, "
        "tensorboard/, rmsprl.log. Next: "
        f"`rmsprl-play {output_dir} --episodes 5 --video play.gif` to watch it, "
        f"`tensorboard --logdir {output_dir}/tensorboard` for the curves, `budget=paper` for "
        "the paper's budget (docs/figures.md: every table and figure)."
    )
