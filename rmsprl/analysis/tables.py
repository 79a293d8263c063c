"""Tables 1–3 of the supplement, rendered from the configs themselves.

Each table is computed by composing the app's config for every case (and method), so what is
printed is what a run uses: a config that drifted from the paper shows here, and the tests
compare every number with the supplement's tables.

    python -m rmsprl.analysis.tables [--out results]
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig

from rmsprl.analysis.markdown import markdown_table, section
from rmsprl.schema import compose_config

log = logging.getLogger(__name__)

CASES = {"two_door": "Case-1", "swimmer": "Case-2", "halfcheetah": "Case-3"}
SELF_PACED = {"rm_sprl": "RM-guided SPRL", "intermediate_sprl": "Intermediate SPRL", "spdl": "SPDL"}


def load(case: str, teacher: str = "rm_sprl") -> DictConfig:
    """The composed config of one (case, method) with the paper's budget and protocol.

    The tables are the supplement's, so they are rendered from ``protocol=paper``; where the
    published code differs (docs/protocols.md) the default protocol runs other values.
    """
    overrides = [f"case={case}", f"teacher={teacher}", "budget=paper", "protocol=paper"]
    return compose_config(overrides)


def _diagonal(matrix: Any) -> list[float]:
    return [float(matrix[i][i]) for i in range(len(matrix))]


def table1_rows() -> list[dict[str, Any]]:
    """Table 1: the self-paced methods' hyperparameters, per case and method."""
    rows = []
    for case, case_name in CASES.items():
        for teacher, method in SELF_PACED.items():
            cfg = load(case, teacher)
            t = cfg.teacher
            rows.append(
                {
                    "case": case_name,
                    "algorithm": method,
                    "epsilon": float(t.epsilon),
                    "k_offset": int(t.k_offset),
                    "zeta": float(t.zeta),
                    "k_alpha": int(t.k_alpha),
                    "n_step": int(cfg.runner.n_step),
                    "sigma_lb": [float(s) for s in t.sigma_lb],
                    "kl_lb": float(t.kl_lb),
                }
            )
    return rows


def table2_rows() -> list[dict[str, Any]]:
    """Table 2: initial and target context distributions (diagonal covariances)."""
    rows = []
    for index, case in enumerate(CASES, start=1):
        c = load(case).case
        rows.append(
            {
                "case": index,
                "mu_init": [float(m) for m in c.initial.mean],
                "sigma_init": _diagonal(c.initial.covariance),
                "mu_target": [float(m) for m in c.target.mean],
                "sigma_target": _diagonal(c.target.covariance),
            }
        )
    return rows


def table3_rows() -> list[dict[str, Any]]:
    """Table 3: GoalGAN's and ALP-GMM's hyperparameters, per case."""
    rows = []
    for index, case in enumerate(CASES, start=1):
        gg, ag = load(case, "goal_gan").teacher, load(case, "alp_gmm").teacher
        rows.append(
            {
                "case": index,
                "noise": float(gg.noise),
                "n_rollout_gg": int(gg.n_rollout),
                "p_success": float(gg.p_success),
                "p_rand": float(ag.p_rand),
                "n_rollout_ag": int(ag.n_rollout),
                "buffer_size": int(ag.buffer_size),
            }
        )
    return rows


TABLES = {
    "table1": (
        "Table 1: hyperparameters of the self-paced methods",
        table1_rows,
        {
            "case": "",
            "algorithm": "Algorithm",
            "epsilon": "ε",
            "k_offset": "K_OFFSET",
            "zeta": "ζ",
            "k_alpha": "K_α",
            "n_step": "n_STEP",
            "sigma_lb": "σ_LB",
            "kl_lb": "D_KL-LB",
        },
    ),
    "table2": (
        "Table 2: initial and target context distributions",
        table2_rows,
        {
            "case": "Case",
            "mu_init": "μ_INIT",
            "sigma_init": "Σ_INIT (diagonal)",
            "mu_target": "μ_TARGET",
            "sigma_target": "Σ_TARGET (diagonal)",
        },
    ),
    "table3": (
        "Table 3: hyperparameters of GoalGAN and ALP-GMM",
        table3_rows,
        {
            "case": "Case",
            "noise": "δ_NOISE",
            "n_rollout_gg": "n_ROLLOUT (GG)",
            "p_success": "p_SUCCESS",
            "p_rand": "p_RAND",
            "n_rollout_ag": "n_ROLLOUT (AG)",
            "buffer_size": "s_BUFFER",
        },
    ),
}


def render(name: str) -> str:
    """One table (``table1``, ``table2`` or ``table3``) as a titled Markdown section."""
    title, rows, headers = TABLES[name]
    table = pd.DataFrame(
        [[row[key] for key in headers] for row in rows()], columns=[*headers.values()]
    )
    # A config's numbers as written (16384, 1.6e-07), not to 4 significant digits.
    return section(title, markdown_table(table, float_format="g"), 3)


def main() -> None:
    parser = argparse.ArgumentParser(description="Render the supplement's Tables 1–3 from conf/.")
    parser.add_argument("tables", nargs="*", help=f"any of {', '.join(TABLES)} (default: all)")
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    args = parser.parse_args()
    unknown = sorted(set(args.tables) - set(TABLES))
    if unknown:
        parser.error(f"tables: unknown {', '.join(unknown)}; allowed: {', '.join(TABLES)}")
    args.tables = args.tables or list(TABLES)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.tables:
        text = render(name)
        (args.out / f"{name}.md").write_text(text)
        print(text)
        log.info("wrote %s", args.out / f"{name}.md")


if __name__ == "__main__":
    main()
