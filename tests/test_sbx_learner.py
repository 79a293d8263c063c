"""``learner=sbx_sac``: SAC from sbx-rl (JAX) through the app, resumed exactly, bad keys.

Needs the ``sbx`` extra, which ``make test`` installs (``EXTRAS=dev,sbx``); without it these
tests fail to import rather than pass unseen.
"""

import os
import shutil
import subprocess
import sys

import flax.linen as nn
import pytest
from conftest import TINY, metrics_rows, resumable, resumed_after_interruption, run_app

from rmsprl.app.build import build_runner
from rmsprl.errors import ConfigError
from rmsprl.learners.sbx_sac import SAC, flax_activation
from rmsprl.rundir.layout import FINISHED, run_status

SBX = ["learner=sbx_sac"]
# As in test_resume.py: iteration boundaries fall inside rollouts (203 is no multiple of the
# 5 * 8 steps between two training calls).
RESUMABLE = resumable(5)


def test_learner_has_the_case_settings_at_sb3s_update_to_data_ratio(compose_config, tmp_path):
    learner = build_runner(compose_config(*SBX, "budget=paper"), tmp_path).learner
    assert isinstance(learner, SAC)
    assert learner.gamma == 0.98 and learner.learning_rate == 3e-4
    assert learner.buffer_size == 150_000 and learner.batch_size == 64
    assert learner.learning_starts == 500
    # One gradient step per 5 env steps, as SB3's SAC with train_freq 5: 8 at a time.
    assert (learner.train_freq.frequency, learner.gradient_steps) == (40, 8)
    assert learner.policy.net_arch_pi == learner.policy.net_arch_qf == [64, 64]
    assert learner.policy.activation_fn is nn.tanh


def test_torch_activation_names_map_to_flax():
    assert flax_activation("torch.nn.ReLU") is nn.relu
    assert flax_activation("flax.linen.gelu") is nn.gelu
    with pytest.raises(ConfigError, match="no flax activation for 'torch.nn.Magic'"):
        flax_activation("torch.nn.Magic")


def test_tiny_run_through_the_app(tmp_path):
    run_dir = tmp_path / "run"
    result = run_app(*SBX, *TINY, run_dir=run_dir)
    assert result.returncode == 0, result.stderr
    rows = metrics_rows(run_dir)
    assert [int(r["env_steps"]) for r in rows] == [200, 400, 600]
    assert rows[1]["eval_success"] != "" and rows[2]["eval_return"] != ""
    policy = SAC.load(run_dir / "policy.zip")
    action, _ = policy.predict(policy.observation_space.sample())
    assert policy.action_space.contains(action)
    assert run_status(run_dir, None)[0] == FINISHED
    # A run finished before finished.json existed (and before a final checkpoint was kept):
    # sbx's zip has no policy.pth, and is whole.
    (run_dir / "finished.json").unlink()
    shutil.rmtree(run_dir / "checkpoints")
    assert run_status(run_dir, None) == (FINISHED, "")


def test_interrupted_sbx_run_resumes_to_the_same_rows_and_values(compose_config, tmp_path):
    """Same seed, same metrics; and a run resumed from a checkpoint ends as one never stopped."""
    build_runner(compose_config(*SBX, *RESUMABLE), tmp_path / "reference").run()
    rows = resumed_after_interruption([*SBX, *RESUMABLE], tmp_path / "run", 3)
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4, 5]
    reference = metrics_rows(tmp_path / "reference")
    assert metrics_rows(tmp_path / "run") == reference
    assert {r["eval_return"] for r in reference} != {""}


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        (
            "+learner.gradient_stepz=4",
            "learner.gradient_stepz: learner has no key 'gradient_stepz'; allowed: batch_size,",
        ),
        ("learner.updates_per_call=0", "learner.updates_per_call: must be an integer in [1, 4096]"),
        ("learner.updates_per_call=abc", "learner.updates_per_call: Value 'abc' of type 'str'"),
    ],
)
def test_bad_learner_config_stops_with_one_line(tmp_path, override, expected):
    result = run_app(*SBX, override, run_dir=tmp_path / "run")
    assert result.returncode == 2, result.stderr
    output = result.stdout + result.stderr
    assert "Traceback" not in output
    errors = [line for line in output.splitlines() if "invalid config" in line]
    assert len(errors) == 1 and expected in errors[0], output


@pytest.mark.parametrize("module", ["rmsprl.learners.sbx_sac", "rmsprl.learners.batched_sac"])
def test_the_jax_learners_run_xla_on_one_thread_and_keep_the_users_flags(module):
    command = f"import os, {module}, jax; print(os.environ['XLA_FLAGS'])"
    env = {**os.environ, "XLA_FLAGS": "--xla_dump_to=/tmp/none"}
    result = subprocess.run(
        [sys.executable, "-c", command], capture_output=True, text=True, env=env, timeout=120
    )
    assert result.stdout.split() == [
        "--xla_dump_to=/tmp/none",
        "--xla_cpu_multi_thread_eigen=false",
    ]
    assert "imported before" not in result.stderr
