"""Shared helpers for the benchmark scripts: compose the app's config, hold and print figures.

Every script's ``measure(args)`` returns :class:`Figure` objects; its ``main`` prints them as
``name: value`` lines, and ``bench/run_all.py`` (``make bench``) gathers every script's lines
at the end. A figure measured repeatedly prints its median with min/median/max; a ratio of two
things measured side by side is the median of the per-pair ratios (A and B alternate, so
machine noise hits both members of a pair alike).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from rmsprl.app.cores import pin_threads
from rmsprl.schema import compose_config

# The cores this process may run on when the bench started (before one_core()).
ALL_CORES = frozenset(os.sched_getaffinity(0))


# Set (by bench/two_groups.py) for a run that must stay free to use any core.
ANY_CORE = "RMSPRL_BENCH_ANY_CORE"


def one_core() -> None:
    """Run this process (every thread) on one core, the lowest it may use, unless ``ANY_CORE``
    is set: every figure of the bench is per core (XLA's pool, left free on two cores, moves a
    group's small operations from core to core, and spreads the large ones over both)."""
    if not os.environ.get(ANY_CORE):
        pin_threads({min(ALL_CORES)})


# What a summary line looks like: ``name: value`` then, optionally, a unit and the spread.
LINE = re.compile(r"^(?P<name>[a-z0-9_]+): (?P<value>[-+0-9.eE]+|nan)(?: .*)?$")


def load_config(*overrides: str) -> DictConfig:
    """The app's config with ``overrides``, as ``python -m rmsprl`` composes it."""
    return compose_config(overrides)


def summary(values: Sequence[float]) -> str:
    return (
        f"min {min(values):.4g} median {statistics.median(values):.4g} max {max(values):.4g} "
        f"(n={len(values)})"
    )


@dataclass(frozen=True)
class Figure:
    """One figure of the summary: its measurements (one for a figure measured once)."""

    name: str
    values: tuple[float, ...]
    unit: str = ""

    @classmethod
    def ratio(cls, name: str, numerators: Sequence[float], denominators: Sequence[float]) -> Figure:
        """The per-pair ratios of two series measured alternately."""
        pairs = zip(numerators, denominators, strict=True)
        return cls(name, tuple(a / b for a, b in pairs), "x")

    @property
    def value(self) -> float:
        return statistics.median(self.values)

    def line(self) -> str:
        text = f"{self.name}: {self.value:.4g}" + (f" {self.unit}" if self.unit else "")
        if len(self.values) > 1:
            text += f"  [{summary(self.values)}]"
        return text


def print_figures(figures: Sequence[Figure]) -> None:
    for figure in figures:
        print(figure.line())


def parse_lines(text: str) -> dict[str, float]:
    """The ``name: value`` lines of ``text`` (what the quick-mode test reads back)."""
    found = (LINE.match(line) for line in text.splitlines())
    return {m["name"]: float(m["value"]) for m in found if m}


def parse_args(
    description: str,
    argv: Sequence[str] | None,
    full: dict[str, Any],
    quick: dict[str, Any],
    *,
    cases: Sequence[str] | None = None,
    quick_cases: Sequence[str] | None = None,
    extra: Callable[[argparse.ArgumentParser], None] | None = None,
) -> argparse.Namespace:
    """Parse ``argv``: the cases to measure (when ``cases`` is given; all of them by default,
    ``quick_cases`` with ``--quick`` where given: a smoke run checks the plumbing on fewer),
    one integer option per setting of ``full`` (``--n-step`` for ``n_step``), ``extra``'s
    options and ``--quick``; settings left unset take ``quick``'s or ``full``'s value."""
    parser = argparse.ArgumentParser(description=description.splitlines()[0])
    if cases is not None:
        parser.add_argument("cases", nargs="*", default=list(cases))
    for key in full:
        parser.add_argument(f"--{key.replace('_', '-')}", type=int)
    if extra is not None:
        extra(parser)
    parser.add_argument(
        "--quick", action="store_true", help="a smoke run in seconds: tiny budgets, 1-2 repeats"
    )
    args = parser.parse_args(argv)
    if args.quick and quick_cases is not None and args.cases == list(cases or ()):
        args.cases = list(quick_cases)
    for key, value in (quick if args.quick else full).items():
        if getattr(args, key, None) is None:
            setattr(args, key, value)
    return args


def per_case(
    args: argparse.Namespace, measure_case: Callable[[argparse.Namespace, str], list[Figure]]
) -> list[Figure]:
    """``measure_case``'s figures for each of ``args.cases``, torch on one thread."""
    import torch

    torch.set_num_threads(1)
    return [figure for case in args.cases for figure in measure_case(args, case)]
