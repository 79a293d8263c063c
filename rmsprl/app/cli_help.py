"""``rmsprl --help``: the config groups a user chooses from, each option with its one-line
summary, and the override names that stay stable, each with its documentation.

The text is made from the configs themselves (an option's summary is the first sentence of
its file's opening comment) and from the schemas' field documentation
(:func:`rmsprl.schema.field_docs`), so it cannot fall behind them;
``conf/hydra/help/rmsprl.yaml`` places it through the resolver ``rmsprl_help``. Internal
groups (``teacher_base``, ``learner_base``, ``protocol_case``, the schemas) are not choices and
are not listed.
"""

from __future__ import annotations

import re
from pathlib import Path

from rmsprl import CONF_DIR, schema

# The groups a user chooses from, in the order a run is described, with what each chooses.
CHOICES = {
    "case": "the task: env, reward machine, target distribution, SAC and teacher settings",
    "teacher": "the curriculum method",
    "budget": "how long a run is (quick: minutes, long: hours, paper: the published budget)",
    "protocol": "whose protocol: the published code's (behind the paper's figures) or the text's",
    "learner": "the SAC implementation",
    "mapping": "the map F from RM transitions to context coordinates (RM-guided SPRL)",
    "tracking": "where each run is also reported: nowhere, MLflow or W&B (docs/tracking.md)",
}
# Launchers and sweepers of a multirun (-m); Hydra's own plugins have no file in conf/.
LAUNCHERS = {
    "basic": "one job after another (Hydra's default)",
    "joblib": "jobs in parallel on this machine (hydra.launcher.n_jobs)",
    "seed_groups": "the seeds of each setting in one process, in lockstep (learner=batched_sac)",
    "submitit_local": "jobs as local submitit processes",
    "slurm": "jobs on a Slurm cluster (conf/hydra/launcher/slurm.yaml)",
    "seed_groups_slurm": "each seed group as one Slurm job (learner=batched_sac, docs/cluster.md)",
}
SWEEPERS = {
    "basic": "every combination of the comma-separated values (Hydra's default)",
    "optuna_grid": "the same grid through Optuna's grid sampler (SQLite, resumable)",
    "tpe": "an Optuna study of the grid's values: TPE, seeds averaged, pruned in rungs (SQLite)",
}
# The override names that are kept stable across versions: (key, schema of its group).
OVERRIDES: tuple[tuple[str, type | None], ...] = (
    ("seed", None),
    ("runner.iterations", schema.RunnerConfig),
    ("runner.n_step", schema.RunnerConfig),
    ("runner.eval_every", schema.RunnerConfig),
    ("runner.keep_checkpoints", schema.RunnerConfig),
    ("runner.progress_bar", schema.RunnerConfig),
    ("evaluation.episodes", schema.EvaluationConfig),
    ("evaluation.deterministic", schema.EvaluationConfig),
    ("env.max_episode_steps", schema.EnvConfig),
    ("teacher.k_offset", schema.SelfPacedTeacherConfig),
    ("teacher.k_alpha", schema.SelfPacedTeacherConfig),
    ("teacher.epsilon", schema.SelfPacedTeacherConfig),
    ("teacher.zeta", schema.SelfPacedTeacherConfig),
    ("teacher.sigma_lb", schema.SelfPacedTeacherConfig),
    ("teacher.kl_lb", schema.SelfPacedTeacherConfig),
    ("learner.learning_rate", schema.SACKeys),
    ("learner.batch_size", schema.SACKeys),
    ("learner.buffer_size", schema.SACKeys),
    ("learner.learning_starts", schema.SACKeys),
    ("learner.ent_coef", schema.SACKeys),
    ("torch_threads", None),
)
TOP_LEVEL_DOCS = {
    "seed": "the run's seed: every random source of the run is seeded from it",
    "torch_threads": "torch's threads (1: two stall on small shared machines)",
}


# A sentence ends at a full stop followed by a space or the end ("et al. 2019" does not end one).
_SENTENCE_END = re.compile(r"(?<!\bal)\.(?:\s|$)")


def summary(path: Path) -> str:
    """An option's one-line summary: the first sentence of its file's opening comment."""
    comment = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        if not line.startswith("# @package"):
            comment.append(line.lstrip("#").strip())
    text = " ".join(comment)
    end = _SENTENCE_END.search(text)
    return text[: end.start() + 1] if end else text


def _rows(rows: dict[str, str], indent: int = 2) -> list[str]:
    width = max(map(len, rows)) + 2
    return [f"{' ' * indent}{name.ljust(width)}{text}" for name, text in rows.items()]


def help_text() -> str:
    """The body of ``--help``: groups, their options, launchers, sweepers and overrides."""
    lines = ["Config groups (group=option; the default marked *):", ""]
    defaults = _defaults()
    for group, what in CHOICES.items():
        lines.append(f"{group}: {what}")
        options = {
            p.stem + ("*" if defaults.get(group) == p.stem else ""): summary(p)
            for p in sorted((CONF_DIR / group).glob("*.yaml"))
        }
        lines += [*_rows(options), ""]
    lines.append("hydra/launcher (with -m): how a multirun's jobs run")
    lines += [*_rows(LAUNCHERS), ""]
    lines.append("hydra/sweeper (with -m): which settings a multirun runs")
    lines += [*_rows(SWEEPERS), ""]
    lines.append("Overrides (key=value) whose names stay stable:")
    docs = {key: _doc(key, owner) for key, owner in OVERRIDES}
    lines += _rows(docs)
    return "\n".join(lines)


def _doc(key: str, owner: type | None) -> str:
    if owner is None:
        return TOP_LEVEL_DOCS[key]
    return schema.field_docs(owner)[key.rsplit(".", 1)[1]]


def _defaults() -> dict[str, str]:
    """Each group's default option, from ``conf/config.yaml``'s defaults list."""
    import yaml

    chosen: dict[str, str] = {}
    for entry in yaml.safe_load((CONF_DIR / "config.yaml").read_text())["defaults"]:
        if isinstance(entry, dict):
            for group, option in entry.items():
                if isinstance(option, str) and "$" not in option:
                    chosen[group] = option
    return chosen
