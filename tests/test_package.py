"""rmsprl as an installed package (issue 19): a wheel built from this checkout, installed (not
editable) into a fresh venv, runs the app through the console script and ``python -m rmsprl``
from a directory that is not this checkout, with the configs and the grid searches it carries.
"""

import ast
import re
import subprocess
import sys
import sysconfig
import zipfile

import pytest
from conftest import REPO

# One iteration of a few hundred steps: the smallest run that writes a whole run directory.
TINY_RUN = [
    "case=two_door",
    "teacher=default",
    "budget=quick",
    "runner.iterations=1",
    "runner.n_step=256",
    "runner.eval_every=1",
    "evaluation.episodes=2",
]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A venv with the wheel installed and this venv's packages as its dependencies (they are
    on sys.path through a .pth line, which does not run this venv's editable-install hooks)."""
    root = tmp_path_factory.mktemp("package")
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w",
         str(root / "dist"), str(REPO)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr
    (wheel,) = (root / "dist").glob("rmsprl-*.whl")
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    site = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    (venv / site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    install = subprocess.run(
        [python, "-m", "pip", "install", "--no-deps", "--no-index", str(wheel)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert install.returncode == 0, install.stderr
    work = root / "elsewhere"
    work.mkdir()
    return wheel, venv, work


def test_the_wheel_carries_the_configs_and_the_sweeps(installed):
    wheel, _, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for path in (REPO / "conf").rglob("*.yaml"):
        assert f"rmsprl/conf/{path.relative_to(REPO / 'conf')}" in names
    for path in (REPO / "sweeps").rglob("*.yaml"):
        assert f"rmsprl/sweeps/{path.relative_to(REPO / 'sweeps')}" in names
    assert "hydra_plugins/rmsprl_seed_groups/seed_groups_launcher.py" in names


@pytest.mark.parametrize("command", [["bin/rmsprl"], ["bin/python", "-m", "rmsprl"]])
def test_the_installed_app_runs_outside_the_checkout(installed, command):
    _, venv, work = installed
    run_dir = work / command[-1]
    result = subprocess.run(
        [str(venv / command[0]), *command[1:], f"hydra.run.dir={run_dir}", *TINY_RUN],
        cwd=work, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert (run_dir / "metrics.csv").read_text().count("\n") == 2  # header and one iteration
    assert "site-packages/rmsprl" in subprocess.run(
        [venv / "bin" / "python", "-c", "import rmsprl; print(rmsprl.__file__)"],
        cwd=work, capture_output=True, text=True,
    ).stdout  # fmt: skip


def test_the_installed_app_finds_its_sweeps_and_launcher(installed):
    _, venv, work = installed
    result = subprocess.run(
        [venv / "bin" / "rmsprl", "-cn", "two_door_rm_sprl", "hydra/launcher=seed_groups",
         "--cfg", "hydra", "--package", "hydra.sweeper.params"],
        cwd=work, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "teacher.k_offset: 60,70" in result.stdout


def test_no_module_of_the_package_imports_the_entry_point():
    """The job's life is `rmsprl.app.jobs`'s: the entry point `rmsprl.__main__` is imported by
    nothing in the package (a launcher's worker process imports `rmsprl.app.jobs` instead)."""
    package = REPO / "rmsprl"
    importers = [
        str(path.relative_to(REPO))
        for path in package.rglob("*.py")
        if path.name != "__main__.py"
        and re.search(
            r"from rmsprl import __main__|import rmsprl\.__main__|from rmsprl\.__main__",
            path.read_text(),
        )
    ]
    assert importers == []


# What trains or steps an env: rmsprl's learners, loop and envs, and the libraries they run on.
TRAINING_MODULES = (
    "rmsprl.learners.batched_sac",
    "rmsprl.learners.sbx_sac",
    "rmsprl.loop.runner",
    "rmsprl.loop.seed_group",
    "rmsprl.loop.curriculum",
    "rmsprl.loop.callbacks",
    "rmsprl.loop.evaluation",
    "rmsprl.envs",
    "gymnasium",
    "stable_baselines3",
    "sbx",
    "torch",
    "jax",
)


def imported_modules(path) -> set[str]:
    """Every module ``path`` imports, anywhere in it (``from rmsprl import x`` as rmsprl.x)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{alias.name}" for alias in node.names}
    return found


def test_the_analysis_reads_run_directories_and_trains_nothing():
    """Nothing under rmsprl/analysis/ imports a learner, the loop, an env or what they run on:
    a study that trains (the learner-equivalence study) lives in bench/."""
    offending = {
        str(path.relative_to(REPO)): sorted(
            m
            for m in imported_modules(path)
            if any(m == t or m.startswith(t + ".") for t in TRAINING_MODULES)
        )
        for path in (REPO / "rmsprl" / "analysis").rglob("*.py")
    }
    assert {k: v for k, v in offending.items() if v} == {}
    assert "rmsprl.learners.batched_sac" in imported_modules(
        REPO / "bench" / "learner_equivalence.py"
    )


def part_of(module: str) -> str | None:
    """The part of rmsprl ``module`` is in: its subpackage (``rmsprl.loop``), or itself for a
    module at the top of the package; None for the package's ``__init__`` and outside rmsprl."""
    names = module.split(".")
    if names[0] != "rmsprl" or len(names) == 1:
        return None
    top = REPO / "rmsprl" / names[1]
    if top.is_dir():
        return f"rmsprl.{names[1]}"
    return f"rmsprl.{names[1]}" if top.with_suffix(".py").is_file() else None


def a_loop(imports: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``imports`` (part -> the parts it imports) as its parts in order, if any."""
    done: set[str] = set()

    def visit(part: str, path: list[str]) -> list[str] | None:
        if part in path:
            return [*path[path.index(part) :], part]
        if part in done:
            return None
        for imported in sorted(imports.get(part, ())):
            if found := visit(imported, [*path, part]):
                return found
        done.add(part)
        return None

    return next((found for part in sorted(imports) if (found := visit(part, []))), None)


def test_no_two_parts_of_the_package_import_each_other():
    """Each subpackage of rmsprl/ and each module at its top is a part; what the parts import
    of each other has no loop, of any length (the teachers did import the loop's episodes
    while the loop imported the teachers)."""
    imports: dict[str, set[str]] = {}
    for path in (REPO / "rmsprl").rglob("*.py"):
        names = path.relative_to(REPO).with_suffix("").parts
        if (part := part_of(".".join(names))) is None:
            continue
        imported = {part_of(m) for m in imported_modules(path)} - {None, part}
        imports.setdefault(part, set()).update(imported)
    assert a_loop(imports) is None, " imports ".join(a_loop(imports) or [])
    assert a_loop({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
