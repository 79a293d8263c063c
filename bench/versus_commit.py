"""The seed group of this checkout against the one of an earlier commit, side by side.

    python bench/versus_commit.py [two_door] [swimmer] [halfcheetah] [--base 16e8d62]
                                  [--n-seeds 10] [--steps 2000] [--repeats 3] [--quick]

(``--quick`` without cases: two_door only.)

The earlier commit (by default the last one before issue 36's work on the group) is checked
out into a temporary git worktree; its ``bench/seed_group.py`` and this checkout's run as
subprocesses, each importing its own ``rmsprl``, one after the other, ``--repeats`` times per
case, each with the settings of its own code (the earlier one with its default seed axis,
map). Both scripts time SB3's SAC beside their group, so each pair also gives both speedups
measured minutes apart. ``seed_group_new_over_old_case<k>`` is the median of the per-pair
ratios of this checkout's group steps/s to the earlier one's; ``seed_group_old_speedup_
case<k>_n<N>`` and ``seed_group_new_speedup_case<k>_n<N>`` the speedups over SB3 each run
measured.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from common import Figure, one_core, parse_args, parse_lines, print_figures, summary

REPO = Path(__file__).resolve().parent.parent
BASE = "16e8d62"  # main before issue 36 (the seed group as Figure 2 was run)
CASES = ("two_door", "swimmer", "halfcheetah")
LABELS = {"two_door": "case1", "swimmer": "case2", "halfcheetah": "case3"}
FULL = {"n_seeds": 10, "steps": 2000, "repeats": 3}
QUICK = {"n_seeds": 2, "steps": 50, "repeats": 1}
# Runs a checkout's bench script with that checkout's rmsprl: the editable install's import
# hook, which points at this checkout, is taken out of the way first.
BOOTSTRAP = """
import runpy, sys
root, script, *argv = sys.argv[1:]
sys.meta_path[:] = [f for f in sys.meta_path
                    if not getattr(f, "__module__", "").startswith("__editable__")]
sys.path[:0] = [root, root + "/bench"]
import rmsprl
print("rmsprl from", rmsprl.__file__, file=sys.stderr)
sys.argv = [script, *argv]
runpy.run_path(script, run_name="__main__")
"""


def run_bench(root: Path, case: str, args: argparse.Namespace, extra: Sequence[str]) -> dict:
    """One run of ``root``'s ``bench/seed_group.py`` on ``case``: its figures."""
    script = root / "bench" / "seed_group.py"
    argv = [case, "--n-seeds", str(args.n_seeds), "--steps", str(args.steps), "--repeats", "1"]
    if args.quick:
        argv += ["--learning-starts", "50"]
    result = subprocess.run(
        [sys.executable, "-c", BOOTSTRAP, str(root), str(script), *argv, *extra],
        cwd=root / "bench",
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    if result.returncode != 0:
        raise RuntimeError(f"{script} {case} failed: {result.stderr[-2000:]}")
    imported = f"rmsprl from {root / 'rmsprl' / '__init__.py'}"
    if imported not in result.stderr:
        raise RuntimeError(f"{script} did not import {root}'s rmsprl")
    return parse_lines(result.stdout)


def measure(args: argparse.Namespace) -> list[Figure]:
    with tempfile.TemporaryDirectory(prefix="rmsprl-base-") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(tree), args.base],
            check=True,
        )
        try:
            return compare(args, tree)
        finally:
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=True
            )


def compare(args: argparse.Namespace, base: Path) -> list[Figure]:
    # This checkout's script without its extras (no sbx runs, no evaluation timing).
    new_extra = ["--sbx-cases", "--eval-repeats", "0"]
    figures = []
    for case in args.cases:
        label, n = LABELS[case], args.n_seeds
        rates = {"old": [], "new": []}
        speedups = {"old": [], "new": []}
        for _ in range(args.repeats):
            for which, root, extra in (("old", base, []), ("new", REPO, new_extra)):
                found = run_bench(root, case, args, extra)
                rates[which].append(found[f"seed_group_steps_per_s_{label}_n{n}"])
                speedups[which].append(found[f"seed_group_speedup_{label}_n{n}"])
        for which in ("old", "new"):
            print(f"  {case}, {which} group of {n}: {summary(rates[which])} env steps/s")
        figures += [
            Figure(f"seed_group_old_speedup_{label}_n{n}", tuple(speedups["old"]), "x"),
            Figure(f"seed_group_new_speedup_{label}_n{n}", tuple(speedups["new"]), "x"),
            Figure.ratio(f"seed_group_new_over_old_{label}", rates["new"], rates["old"]),
        ]
    return figures


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    def base(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--base", default=BASE, help="the earlier commit")

    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES, quick_cases=["two_door"], extra=base)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
