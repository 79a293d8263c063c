"""Hydra's private API, as this project relies on it: each use exercised, so that a Hydra
upgrade that moves or changes one fails here, naming it, before it fails somewhere obscure.

hydra-core is pinned (pyproject.toml); these are the places that pin is for. Each case names
the private function or attribute, the project file that uses it, and what would break.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable

import pytest


def _authorize_everywhere() -> None:
    """``rmsprl/targets.py`` (the allow-list) wraps the one function Hydra authorises each
    ``_target_`` with, in the three modules that import it; they must share it."""
    from hydra._internal import logging_config, target_policy
    from hydra._internal.instantiate import _instantiate2

    original = target_policy._authorize_target_name
    params = list(inspect.signature(original).parameters)
    assert params[:3] == ["target_name", "resolved_from", "full_key"], params
    for module in (_instantiate2, logging_config):
        assert getattr(module, "_authorize_target_name", None) is not None, module.__name__


def _instantiate_calls_authorize() -> None:
    """``hydra.utils.instantiate`` goes through ``_instantiate2._authorize_target_name``: a
    replacement there sees the target's name first (what the allow-list's guard needs)."""
    from hydra._internal.instantiate import _instantiate2
    from hydra.utils import instantiate

    seen: list[str] = []
    original = _instantiate2._authorize_target_name
    _instantiate2._authorize_target_name = lambda name, *a, **k: seen.append(name)
    try:
        instantiate({"_target_": "builtins.dict", "a": 1})
    finally:
        _instantiate2._authorize_target_name = original
    assert seen == ["builtins.dict"], seen


def _run_and_report() -> None:
    """``rmsprl/__main__.py`` reports an exception the way Hydra does (one line, exit 1) with
    ``hydra._internal.utils.run_and_report``."""
    from hydra._internal.utils import run_and_report

    def fail() -> None:
        raise ValueError("the message")

    with pytest.raises(SystemExit) as exit_info:
        run_and_report(fail)
    assert exit_info.value.code == 1


def _core_plugins() -> None:
    """``rmsprl/targets.py`` allows ``hydra._internal.core_plugins.``: Hydra's basic launcher
    and sweeper live there, and the default configs name them."""
    for module, name in (("basic_launcher", "BasicLauncher"), ("basic_sweeper", "BasicSweeper")):
        found = importlib.import_module(f"hydra._internal.core_plugins.{module}")
        assert hasattr(found, name), f"{module}.{name}"


def _singleton_state() -> None:
    """The seed-groups launcher hands Hydra's global state to its worker processes
    (``Singleton.get_state`` / ``set_state``, as Hydra's joblib launcher does)."""
    from hydra.core.singleton import Singleton

    state = Singleton.get_state()
    assert isinstance(state, dict) and "instances" in state, sorted(state)
    Singleton.set_state(state)


def _launcher_helpers() -> None:
    """The seed-groups launcher and its jobs call Hydra's launcher helpers by their 1.3
    signatures: ``setup_globals()``, ``configure_log(log_config, verbose_config)``,
    ``filter_overrides(overrides)``, ``run_job(...)`` by keyword."""
    from hydra.core import utils

    assert utils.filter_overrides(["a=1", "hydra.x=2"]) == ["a=1"]
    assert list(inspect.signature(utils.configure_log).parameters)[:2] == [
        "log_config",
        "verbose_config",
    ]
    run_job = set(inspect.signature(utils.run_job).parameters)  # called by keyword
    assert {"task_function", "config", "job_dir_key", "job_subdir_key", "hydra_context"} <= run_job
    utils.setup_globals()


PRIVATE_API: dict[str, tuple[str, Callable[[], None]]] = {
    "hydra._internal.target_policy._authorize_target_name": (
        "rmsprl/targets.py (the allow-list's guard)",
        _authorize_everywhere,
    ),
    "hydra._internal.instantiate._instantiate2._authorize_target_name": (
        "rmsprl/targets.py (the allow-list's guard)",
        _instantiate_calls_authorize,
    ),
    "hydra._internal.utils.run_and_report": (
        "rmsprl/__main__.py (Hydra's error lines)",
        _run_and_report,
    ),
    "hydra._internal.core_plugins": (
        "rmsprl/targets.py (ALLOWED: Hydra's basic launcher and sweeper)",
        _core_plugins,
    ),
    "hydra.core.singleton.Singleton.get_state/set_state": (
        "hydra_plugins/rmsprl_seed_groups/seed_groups_launcher.py",
        _singleton_state,
    ),
    "hydra.core.utils (setup_globals, configure_log, filter_overrides, run_job)": (
        "hydra_plugins/rmsprl_seed_groups/seed_groups_launcher.py, rmsprl/app/seed_group_jobs.py",
        _launcher_helpers,
    ),
}


@pytest.mark.parametrize("name", list(PRIVATE_API))
def test_the_hydra_private_api_the_project_uses_is_there(name):
    where, exercise = PRIVATE_API[name]
    try:
        exercise()
    except Exception as err:  # any failure: name the API and its user
        import hydra

        pytest.fail(
            f"Hydra {hydra.__version__}: its private API {name}, which {where} relies on, "
            f"changed or is gone ({type(err).__name__}: {err}); hydra-core is pinned for it",
            pytrace=False,
        )
