"""Tables 1–3 rendered from conf/ match the supplement's tables, number for number; the one
Markdown table renderer and the report pieces every report is written with."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rmsprl.analysis import tables
from rmsprl.analysis.markdown import bullet_list, image, link, markdown_table, section

# Copied from the supplement (paper/000_482bb7e660ece261.txt), Tables 1–3.
TABLE1 = [
    # case, algorithm, ε, K_OFFSET, ζ, K_α, n_STEP, σ_LB per dimension, D_KL-LB, dimensions
    ("Case-1", "RM-guided SPRL", 0.05, 70, 0.96, 10, 16384, 4e-3, 8000, 2),
    ("Case-1", "Intermediate SPRL", 0.05, 70, 1.2, 10, 16384, 4e-3, 8000, 2),
    ("Case-1", "SPDL", 0.05, 70, 1.2, 10, 16384, 4e-3, 8000, 2),
    ("Case-2", "RM-guided SPRL", 0.1, 10, 1.0, 5, 16384, 4e-3, 8000, 2),
    ("Case-2", "Intermediate SPRL", 0.1, 10, 4.0, 5, 16384, 4e-3, 8000, 2),
    ("Case-2", "SPDL", 0.1, 10, 4.0, 5, 16384, 4e-3, 8000, 2),
    ("Case-3", "RM-guided SPRL", 0.05, 80, 1.0, 0, 16384, 4e-3, 8000, 3),
    ("Case-3", "Intermediate SPRL", 0.05, 80, 4.0, 0, 16384, 4e-3, 8000, 3),
    ("Case-3", "SPDL", 0.05, 80, 4.0, 0, 16384, 4e-3, 8000, 3),
]
TABLE2 = [
    (1, [0, 0], [0.25, 0.25], [2, 2], [1, 1]),
    (2, [0, 1], [0.1, 0.1], [-0.6, 1.6], [1.6e-7, 1.6e-7]),
    (3, [1, 4, 7], [0.25, 0.25, 0.25], [4, 7, 10], [1.6e-7, 1.6e-7, 1.6e-7]),
]
TABLE3 = [
    (1, 0.1, 100, 0.3, 0.2, 200, 1000),
    (2, 0.1, 100, 0.3, 0.3, 200, 1000),
    (3, 0.1, 100, 0.3, 0.3, 200, 1000),
]


def test_table1_matches_the_supplement():
    rows = tables.table1_rows()
    assert len(rows) == len(TABLE1)
    for row, (case, algo, eps, k_off, zeta, k_alpha, n_step, sigma, kl_lb, dim) in zip(
        rows, TABLE1, strict=True
    ):
        assert (row["case"], row["algorithm"]) == (case, algo)
        assert row["epsilon"] == pytest.approx(eps) and row["zeta"] == pytest.approx(zeta)
        assert (row["k_offset"], row["k_alpha"], row["n_step"]) == (k_off, k_alpha, n_step)
        assert row["sigma_lb"] == pytest.approx([sigma] * dim) and row["kl_lb"] == kl_lb


def test_table2_matches_the_supplement():
    rows = tables.table2_rows()
    for row, (case, mu0, s0, mu1, s1) in zip(rows, TABLE2, strict=True):
        assert row["case"] == case
        assert row["mu_init"] == pytest.approx(mu0) and row["sigma_init"] == pytest.approx(s0)
        assert row["mu_target"] == pytest.approx(mu1)
        assert row["sigma_target"] == pytest.approx(s1, rel=1e-12)


def test_table3_matches_the_supplement():
    rows = tables.table3_rows()
    for row, expected in zip(rows, TABLE3, strict=True):
        got = tuple(row[k] for k in ("case", "noise", "n_rollout_gg", "p_success", "p_rand"))
        got += (row["n_rollout_ag"], row["buffer_size"])
        assert got == pytest.approx(expected)


def test_markdown_rendering(tmp_path):
    text = tables.render("table2")
    assert text.startswith("### Table 2")
    assert "| 2 | (0, 1) | (0.1, 0.1) | (-0.6, 1.6) | (1.6e-07, 1.6e-07) |" in text
    assert len([line for line in text.splitlines() if line.startswith("| ")]) == 4


def test_one_markdown_table_for_every_report():
    table = pd.DataFrame(
        {"name": ["a|b", None], "value": [0.123456, np.nan], "mean": [[0.5, 16384.0], (1, 2)]}
    )
    assert markdown_table(table, missing="—").splitlines() == [
        "| name | value | mean |",
        "|---|---|---|",
        "| a\\|b | 0.1235 | (0.5, 1.638e+04) |",
        "| — | — | (1, 2) |",
    ]
    assert "| a\\|b | 0.123456 | (0.5, 16384) |" in markdown_table(table, float_format="g")
    ranks = pd.DataFrame({"rank": pd.array([1, None], dtype="Int64")})
    assert markdown_table(ranks).splitlines()[2:] == ["| 1 |", "|  |"]


def test_the_report_pieces():
    assert section("Title", "body\n", 2) == "## Title\n\nbody\n"
    assert image("Figure 2", Path("results/quick/fig2.png")) == "![Figure 2](fig2.png)\n"
    assert link("table1", "table1.md") == "[table1](table1.md)"
    assert bullet_list(["a", "b"]) == "- a\n- b\n" and bullet_list([]) == ""
