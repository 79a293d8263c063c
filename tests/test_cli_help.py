"""``rmsprl --help`` (issue 19): the groups a user chooses from, every option with a one-line
summary, the stable override names with their documentation, and none of the internal groups."""

import subprocess
import sys

import pytest
from conftest import CONF, REPO

from rmsprl.app import cli_help


@pytest.fixture(scope="module")
def help_text():
    result = subprocess.run(
        [sys.executable, "-m", "rmsprl", "--help"], cwd=REPO, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_every_option_of_every_group_has_its_line(help_text):
    lines = help_text.splitlines()
    for group in cli_help.CHOICES:
        options = sorted(p.stem for p in (CONF / group).glob("*.yaml"))
        assert options, group
        for option in options:
            (line,) = [ln for ln in lines if ln.split() and ln.split()[0].rstrip("*") == option
                       and ln.startswith("  ") and group in _group_of(lines, ln)]  # fmt: skip
            summary = line.split(None, 1)[1]
            assert summary.endswith((".", ")")), (group, option, summary)


def _group_of(lines: list[str], line: str) -> str:
    """The group heading above ``line``."""
    index = lines.index(line)
    return next(ln for ln in reversed(lines[:index]) if ln and not ln.startswith(" "))


def test_the_defaults_are_marked(help_text):
    assert "  two_door*" in help_text and "  rm_sprl*" in help_text and "  quick*" in help_text


def test_the_stable_overrides_have_their_documentation(help_text):
    for key, _ in cli_help.OVERRIDES:
        (line,) = [ln for ln in help_text.splitlines() if ln.split()[:1] == [key]]
        assert len(line.split()) > 2, key
    assert "runner.iterations         curriculum iterations (set by the budget)" in help_text


def test_internal_groups_and_hydra_stock_text_are_not_shown(help_text):
    for internal in ("teacher_base", "learner_base", "protocol_case", "learner_study", "schema/"):
        assert internal not in help_text
    assert "Powered by Hydra" not in help_text and "== Config ==" not in help_text
    assert "seed_groups" in help_text and "optuna_grid" in help_text and "  tpe " in help_text


def test_a_summary_is_the_first_sentence_of_the_opening_comment(tmp_path):
    option = tmp_path / "x.yaml"
    option.write_text(
        "# @package _global_\n# ALP-GMM (Portelas et al. 2019): a mixture, over\n"
        "# two lines. More detail.\nkey: 1\n# not the opening comment.\n"
    )
    assert cli_help.summary(option) == "ALP-GMM (Portelas et al. 2019): a mixture, over two lines."
