"""``python -m rmsprl.app.check_mapping case=<case>``: is the reward-machine-context map F
sufficient?

In the paper an expert writes F by hand (supplement B.2.1); a wrong F silently biases
RM-guided SPRL. This tool probes the case's labelling function (every cell and move of the
two-door grid; rollout and sampled steps around the flags for the MuJoCo cases), checks that
every pair of contexts agreeing on F(q, q') agrees on whether ``(q, q')`` happens, derives the
smallest sufficient set of every RM transition (Theorem 2) and prints both side by side. Exit
status: 0 if the configured F is sufficient on the probes, 1 if not, 2 on a bad config.

The configured F is the case's ``case.mapping``, or the env's when that is null, so
``case.mapping={0-0:[],0-1:[0],...}`` checks one of your own (write keys ``q-q'``: Hydra reads
``1_1`` as the integer 11). The probe settings are those of
``conf/mapping/derived.yaml`` (``mapping.probe.pairs=256`` and so on), the same ones that
``python -m rmsprl mapping=derived`` uses to train RM-guided SPRL with the derived F. The
probing and the derivation are :mod:`rmsprl.reward_machines.derive`'s, on the probe set each
env provides (``env.probe_set``); this module is the command line and the report.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable, Sequence

from hydra.errors import HydraException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmsprl import schema
from rmsprl.config_errors import config_section
from rmsprl.errors import ConfigError
from rmsprl.reward_machines.derive import (
    ProbeSettings,
    expert_mapping,
    format_entries,
    probe_mapping,
)
from rmsprl.reward_machines.probe import ProbeReport

log = logging.getLogger("rmsprl.app.check_mapping")


def _set(indices: Iterable[int] | None) -> str:
    return "-" if indices is None else "{" + ", ".join(map(str, indices)) + "}"


def format_report(report: ProbeReport, probes_line: str) -> str:
    """The report: a table per RM transition, then each violation with one example."""
    header = ("transition", "expert F", "derived F", "status", "probes seen", "violating")
    table = [header]
    for row in report.rows:
        q, q2 = row.transition
        table.append(
            (
                f"({q},{q2})",
                _set(row.expert),
                _set(row.derived),
                row.status,
                str(row.observed),
                str(row.violation.probes) if row.violation else "-",
            )
        )
    for q, q2 in report.skipped:
        table.append((f"({q},{q2})", "", "", "skipped", "", ""))
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines = [probes_line, "context indices are 0-based (the supplement writes them 1-based)", ""]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)) for r in table]
    if report.skipped:
        lines.append("skipped: self-loops of terminal RM states, which are never taken")
    lines.append("")
    if report.violations:
        lines.append(f"VIOLATIONS of the configured F ({len(report.violations)} transitions):")
        for row in report.violations:
            extra = sorted(set(row.derived) - set(row.expert or ()))
            example = row.violation.example.describe(report.probe_set)
            lines.append(
                f"  ({row.transition[0]},{row.transition[1]}) on {row.violation.probes} probe "
                f"steps; needs coordinate(s) {extra}. Example: {example}"
            )
    else:
        lines.append("no violations: the configured F is sufficient on every probe")
    lines.append(f"derived F as an override: case.mapping={format_entries(report.derived)}")
    return "\n".join(lines)


def check(cfg: DictConfig) -> int:
    """Run the check for a composed config; the exit status (0 sufficient, 1 violations)."""
    with config_section("env"):
        env = instantiate(cfg.env)()
    try:
        base = env.unwrapped
        expert = expert_mapping(base, cfg.case.get("mapping"))
        settings = ProbeSettings.from_config(cfg.mapping.get("probe"))
        report = probe_mapping(base, settings, expert)
    finally:
        env.close()
    source = "case.mapping" if cfg.case.get("mapping") is not None else "the env's (supplement)"
    line = (
        f"case {cfg.case.name}: F from {source}; {report.steps} env steps, {report.probes} "
        f"(RM state, step) probes, {report.contexts} contexts; seed {settings.seed}; "
        f"{report.seconds:.2f} s"
    )
    log.info("%s", format_report(report, line))
    return 1 if report.violations else 0


USAGE = """usage: python -m rmsprl.app.check_mapping [case=two_door|swimmer|halfcheetah]
       [OVERRIDE ...]

Checks the reward-machine-context map F of a case (case.mapping, or the env's) by probing the
labelling function, and derives the smallest sufficient F. Overrides as in the main app, e.g.
  case.mapping={0-0:[],0-1:[0],...}   check your own map (keys q-q': Hydra reads 1_1 as 11)
  mapping.probe.pairs=256             probe harder (settings: conf/mapping/derived.yaml)
Exit status: 0 sufficient, 1 violations found, 2 bad config."""


def compose_config(overrides: Sequence[str]) -> DictConfig:
    """The app's config with ``overrides``, its probe settings from ``mapping=derived``."""
    return schema.compose_config(["mapping=derived", *overrides], job_name="check_mapping")


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout)
    logging.getLogger("rmsprl").setLevel(logging.INFO)
    if any(arg in ("-h", "--help") for arg in args):
        log.info("%s", USAGE)
        return 0
    try:
        if any(arg.split("=")[0].lstrip("+~") == "mapping" for arg in args):
            raise ConfigError(
                "mapping",
                "is fixed to 'derived' here (its probe settings); override mapping.probe.*",
            )
        cfg = compose_config(args)
        OmegaConf.resolve(cfg.case)
        return check(cfg)
    except ConfigError as err:
        log.error("invalid config: %s", err)
        return 2
    except (HydraException, OmegaConfBaseException) as err:
        log.error("invalid config: %s", str(err).splitlines()[0])
        return 2


if __name__ == "__main__":
    sys.exit(main())
