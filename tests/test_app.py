"""The Hydra app end to end: every option composes and runs, same seed → same metrics,
bad input stops before any work with one line naming the field."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import CONF, TINY, run_app

from rmsprl.__main__ import build_runner
from rmsprl.runner import TIMING_COLUMNS, metric_columns
from rmsprl.teachers import ALPGMMTeacher, DefaultTeacher, GoalGANTeacher, SelfPacedTeacher

TEACHERS = sorted(p.stem for p in (CONF / "teacher").glob("*.yaml"))
REPO = CONF.parent


def test_every_teacher_option_is_tested():
    assert TEACHERS == [
        "alp_gmm",
        "default",
        "default_star",
        "goal_gan",
        "intermediate_sprl",
        "rm_sprl",
        "rm_sprl_published",
        "spdl",
    ]


@pytest.mark.parametrize(
    ("teacher", "cls", "product", "estimator", "zeta"),
    [
        ("default", DefaultTeacher, False, None, None),
        ("default_star", DefaultTeacher, True, None, None),
        ("spdl", SelfPacedTeacher, False, "episode", 1.2),
        ("intermediate_sprl", SelfPacedTeacher, True, "episode", 1.2),
        ("rm_sprl", SelfPacedTeacher, True, "rm", 0.96),
        ("rm_sprl_published", SelfPacedTeacher, True, "rm_published", 0.96),
        ("goal_gan", GoalGANTeacher, False, None, None),
        ("alp_gmm", ALPGMMTeacher, False, None, None),
    ],
)
def test_each_method_selects_its_teacher_and_mdp(
    compose_config, tmp_path, teacher, cls, product, estimator, zeta
):
    cfg = compose_config(f"teacher={teacher}", "budget=paper")
    assert cfg.env.product is product
    runner = build_runner(cfg, tmp_path)
    assert isinstance(runner.teacher, cls)
    obs_dim = runner.learner.observation_space.shape[0]
    assert obs_dim == (2 + 6 + 2 if product else 2 + 2)
    if cls is SelfPacedTeacher:
        t = runner.teacher
        assert (t.estimator, t.zeta, t.epsilon, t.k_offset, t.k_alpha) == (
            estimator,
            zeta,
            0.05,
            70,
            10,
        )
        assert t.sigma_lb.tolist() == [0.004, 0.004] and t.kl_lb == 8000
        assert t.distribution.mean.tolist() == [0.0, 0.0]
    assert (runner.n_step, runner.iterations) == (16384, 350)


def test_learner_has_the_case_1_sac_settings(compose_config, tmp_path):
    learner = build_runner(compose_config(), tmp_path).learner
    assert learner.gamma == 0.98
    assert learner.buffer_size == 150_000 and learner.batch_size == 64
    assert learner.learning_starts == 500 and learner.train_freq.frequency == 5
    net = learner.policy.actor.latent_pi
    assert [m.out_features for m in net if hasattr(m, "out_features")] == [64, 64]
    assert type(net[1]).__name__ == "Tanh"


@pytest.mark.parametrize("teacher", TEACHERS)
def test_smoke_run_writes_metrics_policy_and_teacher(compose_config, tmp_path, teacher):
    runner = build_runner(compose_config(f"teacher={teacher}", *TINY), tmp_path)
    rows = runner.run()
    assert len(rows) == 3
    with (tmp_path / "metrics.csv").open() as f:
        table = list(csv.DictReader(f))
    # GoalGAN and ALP-GMM add their own diagnostics as extra columns.
    assert list(table[0]) == metric_columns(2) + runner.teacher.extra_metric_names()
    assert [int(r["iteration"]) for r in table] == [1, 2, 3]
    assert [int(r["env_steps"]) for r in table] == [200, 400, 600]
    assert table[0]["eval_success"] == "" and table[1]["eval_success"] != ""
    assert table[2]["eval_success"] != ""  # the last iteration is always evaluated
    if teacher.endswith("sprl") or teacher == "spdl":
        # protocol=published: the first update is at the end of iteration K_OFFSET = 1, with
        # every episode since the start; each update reports its step
        assert table[0]["update_ok"] != "" and float(table[0]["update_kl"]) >= 0.0
    assert (tmp_path / "policy.zip").exists()
    assert "rng" in json.loads((tmp_path / "teacher.json").read_text())
    assert any((tmp_path / "tensorboard").iterdir())


def test_same_seed_gives_the_same_contexts_teacher_and_metrics(compose_config, tmp_path):
    def run(run_dir: Path, seed: int) -> tuple[list[dict], np.ndarray, dict]:
        runner = build_runner(compose_config(*TINY, f"seed={seed}"), run_dir)
        rows = runner.run()
        n = runner.learner.replay_buffer.pos
        contexts = runner.learner.replay_buffer.observations[:n, 0, -2:]  # every step's context
        return comparable(rows), contexts, runner.teacher.distribution.state_dict()

    first, contexts, teacher = run(tmp_path / "a", 3)
    again, contexts_again, teacher_again = run(tmp_path / "b", 3)
    assert again == first and teacher_again == teacher
    np.testing.assert_array_equal(contexts_again, contexts)
    assert len(np.unique(contexts, axis=0)) > 1  # several episodes, several contexts
    other, other_contexts, _ = run(tmp_path / "c", 4)
    assert other != first and not np.array_equal(other_contexts, contexts)


def comparable(rows: list[dict]) -> list[dict]:
    """Rows without wall-clock columns, NaN written as None (NaN != NaN)."""
    return [
        {
            k: None if isinstance(v, float) and np.isnan(v) else v
            for k, v in r.items()
            if k not in TIMING_COLUMNS
        }
        for r in rows
    ]


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("teacher.epsilon=0", "teacher.epsilon: must be > 0"),
        ("teacher.zeta=-1", "teacher.zeta: must be >= 0"),
        ("teacher.sigma_lb=[0.1]", "teacher.sigma_lb: must be 2 values"),
        ("case.target.mean=[9.0,0.0]", "teacher.target.mean: [9.0, 0.0] lies outside"),
        ("case.initial.mean=[0.0]", "case.initial.covariance: must be 1x1"),
        (
            "case.target.covariance=[[1.0,2.0],[2.0,1.0]]",
            "case.target.covariance: must be positive",
        ),
        ("runner.n_step=0", "runner.n_step: must be an integer >= 1"),
        ("seed=abc", "seed: must be an integer"),
        ("case.initial.mean=[9.0,0.0]", "teacher.initial.mean: [9.0, 0.0] lies outside"),
        ("teacher.epsilon=abc", "teacher.epsilon: Value 'abc' of type 'str' could not be"),
        ("+teacher.epsilonn=0.1", "teacher.epsilonn: Key 'epsilonn' not in"),
        ("env.product=maybe", "env.product: Value 'maybe' is not a valid bool"),
        ("teacher.k_alpha=-1", "teacher.k_alpha: must be an integer >= 0"),
        ("evaluation.episodes=0", "evaluation.episodes: must be an integer >= 1"),
        ("case.mapping={0-1:[5]}", "case.mapping.context_mapping[(0, 1)]: index 5 out of range"),
        ("case.mapping={0-1:[0]}", "case.mapping.context_mapping: no entry for (0, 0)"),
        ("env.action_map=diagonal", "env.action_map: got 'diagonal'; allowed: equal_bins, rounded"),
        ("env.box.y=[25,32]", "env.box: got {'x': [10, 15], 'y': [25, 32]}; allowed:"),
        ("teacher.warmup_episodes=all", "teacher.warmup_episodes: got 'all'; allowed: drop, keep"),
        ("teacher.alpha_max=-1", "teacher.alpha_max: must be > 0 or null"),
    ],
)
def test_bad_values_stop_with_one_line(tmp_path, override, expected):
    result = run_app(override, run_dir=tmp_path / "run")
    assert result.returncode == 2, result.stderr
    output = result.stdout + result.stderr
    assert expected in output
    assert "Traceback" not in output
    assert [line for line in output.splitlines() if "invalid config" in line] != []
    assert not (tmp_path / "run" / "metrics.csv").exists()


def test_reward_machine_with_an_unreachable_goal_is_refused_in_one_line():
    from rmsprl.reward_machines import RewardMachine, RewardMachineError

    with pytest.raises(RewardMachineError) as err:
        RewardMachine(
            n_states=3,
            initial_state=0,
            goal_states={2},
            sink_states={1},
            transitions=[(0, "wall", 1)],
            rewards={},
        )
    assert "\n" not in str(err.value) and "goal" in str(err.value).lower()
    assert str(err.value).startswith("reward_machine")


def test_unknown_option_is_refused_with_the_choices(tmp_path):
    result = run_app("teacher=magic", run_dir=tmp_path / "run")
    assert result.returncode != 0
    assert "Could not find 'teacher/magic'" in result.stderr
    assert "rm_sprl" in result.stderr  # Hydra lists the available options
    assert "Traceback" not in result.stderr
