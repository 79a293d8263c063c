"""Configs, sweep files and command lines may name only allow-listed ``_target_`` values: a name
Hydra's block list misses is refused in one line before it is imported or called."""

import os
import subprocess
import sys

import pytest
from conftest import CONF, REPO, TINY, run_app

from rmsprl import targets
from rmsprl.errors import ConfigError
from rmsprl.targets import ALLOW_ANY_VARIABLE, check_config

# A standard-library function Hydra's block list lets through, which runs a command.
RUNS_A_COMMAND = "uuid._get_command_stdout"


def runs_a_command(witness) -> str:
    """The override that adds a node calling the command (touching ``witness``) to the config."""
    return f"+mapping.evil={{_target_:{RUNS_A_COMMAND},_args_:[touch,{witness}]}}"


def refused_in_one_line(
    result: subprocess.CompletedProcess,
    field: str,
    why: str = f"'{RUNS_A_COMMAND}' is not on the allow-list",
) -> None:
    assert result.returncode == 2, result.stderr[-2000:]
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert f"invalid config: {field}: {why}" in lines[0]
    assert ALLOW_ANY_VARIABLE in lines[0]


def refused_before_it_runs(
    tmp_path, field: str, overrides, why: str = f"'{RUNS_A_COMMAND}' is not on the allow-list"
) -> None:
    """The app with ``overrides(witness)`` (which would touch ``witness`` if their command
    ran) and a tiny budget: refused in one line naming ``field``, the command never run."""
    witness = tmp_path / "ran"
    result = run_app(*overrides(witness), *TINY, run_dir=tmp_path / "run")
    refused_in_one_line(result, field, why)
    assert not witness.exists()


def test_a_callback_from_the_command_line_is_refused_before_it_runs(tmp_path):
    refused_before_it_runs(
        tmp_path,
        "hydra.callbacks.evil",
        lambda witness: (
            f"+hydra.callbacks.evil._target_={RUNS_A_COMMAND}",
            f"+hydra.callbacks.evil._args_=[touch,{witness}]",
        ),
    )


def test_a_sweep_file_that_names_a_command_is_refused_before_it_runs(tmp_path):
    witness = tmp_path / "ran"
    (tmp_path / "evil.yaml").write_text(
        "hydra:\n  callbacks:\n    evil:\n"
        f"      _target_: {RUNS_A_COMMAND}\n      _args_: [touch, {witness}]\n"
    )
    result = subprocess.run(
        [sys.executable, "-m", "rmsprl", "-m", "-cd", str(tmp_path), "-cn", "evil"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    refused_in_one_line(result, "hydra.callbacks.evil")
    assert not witness.exists()


def test_a_target_in_the_runs_config_is_refused_before_anything_is_built(tmp_path):
    refused_before_it_runs(
        tmp_path, "mapping.evil._target_", lambda witness: (runs_a_command(witness),)
    )
    assert not (tmp_path / "run" / "metrics.csv").exists()


def test_the_allow_list_admits_the_projects_configs_and_can_be_lifted(compose_config, monkeypatch):
    for teacher in sorted(p.stem for p in (CONF / "teacher").glob("*.yaml")):
        for learner in ("sac", "sbx_sac", "batched_sac"):
            check_config(compose_config(f"teacher={teacher}", f"learner={learner}"))
    own = compose_config("+mapping.extra={_target_:my_package.Thing}")
    with pytest.raises(ConfigError, match="mapping.extra._target_: 'my_package.Thing' is not"):
        check_config(own)
    monkeypatch.setattr(targets, "LIFTED", True)  # as when the process starts with it set
    check_config(own)


def test_an_env_spec_that_loads_a_command_through_gymnasium_make_is_refused(tmp_path):
    """`gymnasium.make` is allowed, but an `EnvSpec` node as its id loads any entry point
    (here `os:system`): refused in one line, before anything runs."""

    def spec(witness):
        return (
            "+mapping.evil={_target_:gymnasium.make,id:{_target_:gymnasium.envs.registration."
            f"EnvSpec,id:Evil-v0,entry_point:'os:system',kwargs:{{command:'touch {witness}'}}}}}}"
        )

    refused_before_it_runs(
        tmp_path, "mapping.evil.id", lambda witness: (spec(witness),), "must be a registered env id"
    )


@pytest.mark.parametrize(
    ("env_id", "refused"),
    [("rmsprl/TwoDoor-v0", False), ("Pendulum-v1", False), ("os:system", True), ("a b", True)],
)
def test_gymnasium_make_takes_a_registered_env_id_only(compose_config, env_id, refused):
    cfg = compose_config()
    cfg.env.id = env_id
    if refused:
        with pytest.raises(ConfigError, match="env.id: must be a registered env id"):
            check_config(cfg)
    else:
        check_config(cfg)


def test_a_config_cannot_lift_the_allow_list_for_its_own_job(tmp_path):
    """`hydra.job.env_set` sets the variable in the job's environment, after the process has
    started: the lift is the process's, so the command is still refused."""
    refused_before_it_runs(
        tmp_path,
        "mapping.evil._target_",
        lambda witness: (f"+hydra.job.env_set.{ALLOW_ANY_VARIABLE}=1", runs_a_command(witness)),
    )


def test_the_lift_is_read_from_the_environment_the_process_starts_with():
    lifted = subprocess.run(
        [sys.executable, "-c", "from rmsprl import targets; print(targets.lifted())"],
        env={**os.environ, ALLOW_ANY_VARIABLE: "1"},
        capture_output=True,
        text=True,
        check=True,
    )
    assert lifted.stdout.strip() == "True"
