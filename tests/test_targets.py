"""Configs, sweep files and command lines may name only allow-listed ``_target_`` values: a name
Hydra's block list misses is refused in one line before it is imported or called."""

import subprocess
import sys

import pytest
from conftest import CONF, REPO, TINY, run_app

from rmsprl.errors import ConfigError
from rmsprl.targets import ALLOW_ANY_VARIABLE, check_config

# A standard-library function Hydra's block list lets through, which runs a command.
RUNS_A_COMMAND = "uuid._get_command_stdout"


def refused_in_one_line(result: subprocess.CompletedProcess, field: str) -> None:
    assert result.returncode == 2, result.stderr[-2000:]
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert f"invalid config: {field}: '{RUNS_A_COMMAND}' is not on the allow-list" in lines[0]
    assert ALLOW_ANY_VARIABLE in lines[0]


def test_a_callback_from_the_command_line_is_refused_before_it_runs(tmp_path):
    witness = tmp_path / "ran"
    result = run_app(
        f"+hydra.callbacks.evil._target_={RUNS_A_COMMAND}",
        f"+hydra.callbacks.evil._args_=[touch,{witness}]",
        *TINY,
        run_dir=tmp_path / "run",
    )
    refused_in_one_line(result, "hydra.callbacks.evil")
    assert not witness.exists()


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
    witness = tmp_path / "ran"
    result = run_app(
        f"+mapping.evil={{_target_:{RUNS_A_COMMAND},_args_:[touch,{witness}]}}",
        *TINY,
        run_dir=tmp_path / "run",
    )
    refused_in_one_line(result, "mapping.evil._target_")
    assert not witness.exists()
    assert not (tmp_path / "run" / "metrics.csv").exists()


def test_the_allow_list_admits_the_projects_configs_and_can_be_lifted(compose_config, monkeypatch):
    for teacher in sorted(p.stem for p in (CONF / "teacher").glob("*.yaml")):
        for learner in ("sac", "sbx_sac", "batched_sac"):
            check_config(compose_config(f"teacher={teacher}", f"learner={learner}"))
    own = compose_config("+mapping.extra={_target_:my_package.Thing}")
    with pytest.raises(ConfigError, match="mapping.extra._target_: 'my_package.Thing' is not"):
        check_config(own)
    monkeypatch.setenv(ALLOW_ANY_VARIABLE, "1")
    check_config(own)
