"""The committed reports rebuild, number for number, from the runs committed beside them."""

import re
from pathlib import Path

import pandas as pd
from conftest import REPO

from rmsprl.analysis.figures import make_products

FIG2_PAPER = Path("docs/results/fig2_paper")
# Where and when a report was made: the only lines a rebuild may change.
MADE_AT = re.compile(r"this section made \S+ at commit `[^`]+`")
OUT = re.compile(r"--out \S+")


def without_provenance(text: str) -> str:
    return OUT.sub("--out OUT", MADE_AT.sub("this section made …", text))


def test_the_committed_figure_2_report_rebuilds_from_its_runs(tmp_path, monkeypatch):
    """Issue 18's report: every table (the CSVs) and the section's text, from the 40 kept runs
    of `docs/results/fig2_paper/runs`, as `make fig2 BUDGET=paper RUN_ROOT=… REPORT_DIR=…`
    rebuilds it. Fails when the analysis changes a committed number without the report being
    remade. The PNGs are not compared: their pixels follow the matplotlib version."""
    monkeypatch.chdir(REPO)
    text = make_products(
        "fig2", "paper", [1, 2, 3, 4, 5], FIG2_PAPER / "runs", tmp_path, ["learner=batched_sac"]
    )
    assert "40 of 40 runs finished" in text
    committed = (REPO / FIG2_PAPER / "fig2.md").read_text()
    assert without_provenance(text) == without_provenance(committed)
    tables = sorted(p.name for p in (REPO / FIG2_PAPER).glob("fig2*.csv"))
    assert tables == sorted(p.name for p in tmp_path.glob("fig2*.csv")) and len(tables) == 6
    for name in tables:  # to 1e-9: a numpy release may move a float's last digit
        rebuilt, kept = (pd.read_csv(d / name) for d in (tmp_path, REPO / FIG2_PAPER))
        pd.testing.assert_frame_equal(rebuilt, kept, check_exact=False, rtol=1e-9, obj=name)
