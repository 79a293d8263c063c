"""Every file or folder of the repository that the README names exists."""

import re

from conftest import REPO

TOP_LEVEL = ("rmsprl/", "conf/", "docs/", "sweeps/", "tests/", "bench/", ".ci/")
# Registered env ids look like paths (rmsprl/TwoDoor-v0) and are not files.
ENV_ID = re.compile(r"-v\d+$")


def named_paths(text: str) -> set[str]:
    """Repository paths in `code` spans and Markdown links, without placeholders (<case>)."""
    spans = re.findall(r"`([^`\s]+)`", text) + re.findall(r"\]\(([^)\s]+)\)", text)
    return {
        span.rstrip(".,:;")
        for span in spans
        if span.startswith(TOP_LEVEL) and not ENV_ID.search(span) and not set("<>*…") & set(span)
    }


def test_every_path_the_readme_names_exists():
    paths = named_paths((REPO / "README.md").read_text())
    assert "docs/results/published_protocol/" in paths  # the parser finds what it must
    missing = sorted(p for p in paths if not (REPO / p).exists())
    assert missing == []


def test_the_parser_skips_placeholders_and_env_ids():
    text = "`conf/case/<case>.yaml` `rmsprl/TwoDoor-v0` [x](docs/missing.md) `rmsprl/runner.py`"
    assert named_paths(text) == {"docs/missing.md", "rmsprl/runner.py"}
