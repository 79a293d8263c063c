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
    text = (
        "`conf/case/<case>.yaml` `rmsprl/TwoDoor-v0` [x](docs/missing.md) `rmsprl/loop/runner.py`"
    )
    assert named_paths(text) == {"docs/missing.md", "rmsprl/loop/runner.py"}
    assert relative_links("[a](https://x.org) [b](#top) [c](results/x.md#part)") == {"results/x.md"}


def _make_targets() -> set[str]:
    """Every target of the Makefile, static pattern rules expanded (make's own database)."""
    import subprocess

    database = subprocess.run(
        ["make", "-pRrq", "-f", "Makefile", ":"], cwd=REPO, capture_output=True, text=True
    ).stdout
    return set(re.findall(r"^([A-Za-z][\w.-]*):", database, flags=re.MULTILINE))


# The files whose words a user follows: the pages, the configs' comments, --help.
NAMING_FILES = [
    *PAGES,
    *sorted(str(p.relative_to(REPO)) for p in (REPO / "rmsprl" / "conf").rglob("*.yaml")),
    *sorted(str(p.relative_to(REPO)) for p in (REPO / "sweeps").rglob("*")),
    "Makefile",
]


# ``make <target>`` as a command: in a code span, or at the start of a (comment) line.
COMMAND = re.compile(r"(?:`|^[ \t#]*)make (?:[A-Z_]+=\S+ )*([a-z][\w-]*[a-z0-9])", re.MULTILINE)


def test_every_make_target_a_page_a_config_or_help_names_exists():
    from rmsprl.app.cli_help import help_text

    targets = _make_targets()
    assert {"fig2", "sweep-two_door_rm_sprl", "install"} <= targets  # the parser finds them
    texts = {name: (REPO / name).read_text() for name in NAMING_FILES if (REPO / name).is_file()}
    texts["rmsprl --help"] = help_text()
    named = {
        (where, target)
        for where, text in texts.items()
        for target in COMMAND.findall(text)
        if "%" not in target and "<" not in target
    }
    assert sorted((w, t) for w, t in named if t not in targets) == []


def test_every_stable_override_the_readme_names_is_in_help():
    from rmsprl.app.cli_help import OVERRIDES, help_text

    text = " ".join((REPO / "README.md").read_text().split())
    sentence = text.split("Stable override names: ", 1)[1].split(" and the options of", 1)[0]
    stable = set(re.findall(r"`([\w.]+)`", sentence)) - {"protocol"}  # a group: in --help's
    assert {"seed", "teacher.kl_lb"} <= stable  # the parser finds them
    assert sorted(stable - {key for key, _ in OVERRIDES}) == []
    assert all(f"  {key} " in help_text() for key in stable)
