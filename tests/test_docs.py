"""Every file or folder of the repository that the README and the pages of docs/ name exists,
every relative link resolves, and the README stays short enough to read in five minutes."""

import re
from pathlib import Path

import pytest
from conftest import REPO

TOP_LEVEL = ("rmsprl/", "conf/", "docs/", "sweeps/", "tests/", "bench/", ".ci/")
# Registered env ids look like paths (rmsprl/TwoDoor-v0) and are not files.
ENV_ID = re.compile(r"-v\d+$")
PAGES = ["README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))]
README_LINES = 200


def named_paths(text: str) -> set[str]:
    """Repository paths in `code` spans and Markdown links, without placeholders (<case>)."""
    spans = re.findall(r"`([^`\s]+)`", text) + re.findall(r"\]\(([^)\s]+)\)", text)
    return {
        span.rstrip(".,:;")
        for span in spans
        if span.startswith(TOP_LEVEL) and not ENV_ID.search(span) and not set("<>*…") & set(span)
    }


def relative_links(text: str) -> set[str]:
    """The targets of Markdown links that are neither web addresses nor anchors."""
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    return {link.split("#")[0] for link in links if not re.match(r"[a-z]+:|#", link)}


def _exists(path: str) -> bool:
    """A path of the repository, or a test's node id (``tests/test_x.py::test_y``) whose
    function is in its file."""
    file, _, test = path.partition("::")
    found = (REPO / file).exists()
    return found and (not test or f"def {test.split('[')[0]}(" in (REPO / file).read_text())


@pytest.mark.parametrize("page", PAGES)
def test_every_path_a_page_names_exists(page):
    """Code spans name paths from the repository's root; links are relative to the page."""
    text = (REPO / page).read_text()
    missing = sorted(p for p in named_paths(text) if not _exists(p))
    folder = (REPO / page).parent
    missing += sorted(
        f"link {link}" for link in relative_links(text) if not (folder / link).exists()
    )
    assert missing == []


def test_the_readme_is_short_and_links_every_page_of_docs():
    text = (REPO / "README.md").read_text()
    assert "docs/results/published_protocol/" in named_paths(text)  # the parser finds it
    assert len(text.splitlines()) <= README_LINES
    linked = {Path(link).name for link in relative_links(text)}
    assert {Path(p).name for p in PAGES[1:]} <= linked


def test_the_parser_skips_placeholders_and_env_ids():
    text = "`conf/case/<case>.yaml` `rmsprl/TwoDoor-v0` [x](docs/missing.md) `rmsprl/runner.py`"
    assert named_paths(text) == {"docs/missing.md", "rmsprl/runner.py"}
    assert relative_links("[a](https://x.org) [b](#top) [c](results/x.md#part)") == {"results/x.md"}
