"""The Hydra app end to end: every option composes and runs, same seed → same metrics,
bad input stops before any work with one line naming the field."""

import csv
import json
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from conftest import CONF, TINY, run_app

from rmsprl.app.build import build_runner
from rmsprl.app.jobs import RunFailed, check
from rmsprl.rundir import layout
from rmsprl.rundir.layout import TIMING_COLUMNS, metric_columns
from rmsprl.teachers import ALPGMMTeacher, DefaultTeacher, GoalGANTeacher, SelfPacedTeacher

TEACHERS = sorted(p.stem for p in (CONF / "teacher").glob("*.yaml"))
REPO = Path(__file__).resolve().parent.parent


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
        ("teacher.epsilon=0", "teacher.epsilon: must be a finite number > 0, got 0"),
        ("teacher.zeta=-1", "teacher.zeta: must be a finite number >= 0, got -1"),
        ("teacher.sigma_lb=[0.1]", "teacher.sigma_lb: must be 2 values"),
        ("case.target.mean=[9.0,0.0]", "case.target.mean: [9.0, 0.0] lies outside"),
        ("case.initial.mean=[0.0]", "case.initial.covariance: must be 1x1"),
        (
            "case.target.covariance=[[1.0,2.0],[2.0,1.0]]",
            "case.target.covariance: must be positive",
        ),
        ("runner.n_step=0", "runner.n_step: must be an integer in [1, 10000000], got 0"),
        ("seed=abc", "seed: must be an integer"),
        ("case.initial.mean=[9.0,0.0]", "case.initial.mean: [9.0, 0.0] lies outside"),
        ("teacher.epsilon=abc", "teacher.epsilon: Value 'abc' of type 'str' could not be"),
        ("+teacher.epsilonn=0.1", "teacher.epsilonn: teacher has no key 'epsilonn'; did you"),
        ("teacher.epsilonn=0.1", "teacher.epsilonn: teacher has no key 'epsilonn'; did you"),
        ("techer=spdl", "techer: no config group or key 'techer'; did you mean teacher?"),
        ("runner.iteratons=3", "runner.iteratons: runner has no key 'iteratons'; did you mean"),
        (
            "case.sac.learning_rat=0.1",
            "case.sac.learning_rat: case.sac has no key 'learning_rat'; did you mean "
            "case.sac.learning_rate?",
        ),
        ("teacher.qqq=1", "teacher.qqq: teacher has no key 'qqq'; allowed: alpha_discount,"),
        ("case.self_paced.epsilon=abc", "case.self_paced.epsilon: Value 'abc' of type 'str'"),
        ("case.target.mean=[a,0.0]", "case.target.mean[0]: Value 'a' of type 'str'"),
        ("learner.batch_size=big", "learner.batch_size: Value 'big' of type 'str' could not"),
        ("env.product=maybe", "env.product: Value 'maybe' is not a valid bool"),
        ("teacher.k_alpha=-1", "teacher.k_alpha: must be an integer in [0, 100000], got -1"),
        ("evaluation.episodes=0", "evaluation.episodes: must be an integer in [1, 10000], got 0"),
        ("case.mapping={0-1:[5]}", "case.mapping.context_mapping[(0, 1)]: index 5 out of range"),
        ("case.mapping={0-1:[0]}", "case.mapping.context_mapping: no entry for (0, 0)"),
        ("env.action_map=diagonal", "env.action_map: got 'diagonal'; allowed: equal_bins, rounded"),
        ("env.box.y=[25,32]", "env.box: got {'x': [10, 15], 'y': [25, 32]}; allowed:"),
        (
            "teacher.warmup_episodes=all",
            "teacher.warmup_episodes: Invalid value 'all', expected one of [drop, keep]",
        ),
        ("teacher.alpha_max=-1", "teacher.alpha_max: must be a finite number > 0 or null"),
    ],
)
def test_bad_values_stop_with_one_line(tmp_path, override, expected):
    """One format for every bad value, found while composing or while checking: one line on
    stderr, ``rmsprl: invalid config: <field as written>: …``, no schema class named."""
    result = run_app(override, run_dir=tmp_path / "run")
    assert result.returncode == 2, result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"rmsprl: invalid config: {expected}"), line
    assert "Config'" not in line and "Traceback" not in result.stdout
    assert "invalid config" not in result.stdout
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


# The issue-15 catalogue: values that gave a traceback, were accepted silently, or exhausted
# memory, each with the one line it gets now (the field as the user wrote it, what is allowed).
BAD_VALUES = [
    ("seed=-1", "seed: must be an integer in [0, 4294967295], got -1"),
    ("seed=99999999999999", "seed: must be an integer in [0, 4294967295], got 99999999999999"),
    ("learner.learning_rate=-1", "learner.learning_rate: must be a finite number > 0, got -1"),
    ("learner.learning_rate=0", "learner.learning_rate: must be a finite number > 0, got 0"),
    ("env.max_episode_steps=0", "env.max_episode_steps: must be an integer in [1, 1000000] or"),
    ("env.max_episode_steps=-1", "env.max_episode_steps: must be an integer in [1, 1000000] or"),
    ("learner.train_freq=0", "learner.train_freq: must be an integer in [1, 10000000], got 0"),
    ("teacher.epsilon=inf", "teacher.epsilon: must be a finite number, got inf"),
    ("learner.batch_size=0", "learner.batch_size: must be an integer in [1, 65536], got 0"),
    ("learner.buffer_size=0", "learner.buffer_size: must be an integer in [1, 10000000], got 0"),
    ("runner.n_step=1000000000000", "runner.n_step: must be an integer in [1, 10000000], got"),
    (
        "runner.n_step=1000000 runner.iterations=1000",
        "runner.n_step: n_step x iterations must be <= 100000000 env steps, got",
    ),
    ("evaluation.episodes=1000000000", "evaluation.episodes: must be an integer in [1, 10000]"),
    ("case.gamma=1.5", "case.gamma: must be a number in (0, 1], got 1.5"),
    ("case.sac.batch_size=0", "case.sac.batch_size: must be an integer in [1, 65536], got 0"),
    ("case.self_paced.epsilon=inf", "case.self_paced.epsilon: must be a finite number, got inf"),
    ("teacher.sigma_lb=[inf,1.0]", "teacher.sigma_lb: must be a finite number, got inf"),
    ("learner.ent_coef=auto_0", "learner.ent_coef: must be auto, auto_<initial value > 0> or"),
    ("torch_threads=0", "torch_threads: must be an integer in [1, 256], got 0"),
    ("case.sac.net_arch=[0]", "case.sac.net_arch: must be a list of layer widths, integers in"),
    ("case.sac.net_arch=[]", "case.sac.net_arch: must be a list of layer widths, integers in"),
    ("case.sac.activation_fn=torch.nn.relu", "case.sac.activation_fn: must be a torch.nn class"),
]


@pytest.mark.parametrize(("override", "expected"), BAD_VALUES, ids=[o for o, _ in BAD_VALUES])
def test_every_bad_value_is_refused_before_any_work_in_one_line(
    compose_config, tmp_path, override, expected
):
    keys = {o.split("=", 1)[0] for o in override.split()}
    tiny = [o for o in TINY if o.split("=", 1)[0] not in keys]
    cfg = compose_config(*tiny, *override.split())
    tracemalloc.start()
    with pytest.raises(RunFailed) as err:
        check(cfg, tmp_path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert err.value.code == 2
    assert str(err.value).startswith(f"invalid config: {expected}")
    assert "\n" not in str(err.value)
    assert peak < 200e6  # evaluation.episodes=1e9 allocated 3 GB before it was checked
    assert list(tmp_path.iterdir()) == []


def test_an_integer_matrix_is_taken_where_floats_are(compose_config, tmp_path):
    runner, _ = check(compose_config(*TINY, "case.target.covariance=[[1,0],[0,1]]"), tmp_path)
    assert runner.teacher.target.cholesky.tolist() == [[1.0, 0.0], [0.0, 1.0]]


def test_the_largest_seed_runs(compose_config, tmp_path):
    runner, _ = check(compose_config(*TINY, "runner.iterations=1", "seed=4294967295"), tmp_path)
    assert len(runner.run()) == 1


@pytest.mark.parametrize(
    ("override", "line"),
    [
        (
            "case=nonexistent",
            "case: no option 'nonexistent'; allowed: halfcheetah, swimmer, two_door",
        ),
        (
            "learner=nonexistent",
            "learner: no option 'nonexistent'; allowed: batched_sac, sac, sbx_sac",
        ),
        ("teacher=magic", "teacher: no option 'magic'; allowed: alp_gmm, default, default_star"),
    ],
)
def test_an_unknown_option_is_refused_in_one_line_with_the_choices(tmp_path, override, line):
    result = run_app(override, run_dir=tmp_path / "run")
    assert result.returncode == 2
    [printed] = result.stderr.strip().splitlines()
    assert printed.startswith(f"rmsprl: invalid config: {line}")
    assert result.stdout == "" and not (tmp_path / "run").exists()


@pytest.mark.parametrize("multirun", [False, True], ids=["run", "multirun"])
def test_the_app_runs_in_the_directory_run_files_names(tmp_path, multirun):
    """hydra.run.dir and hydra.sweep.subdir are rmsprl.rundir.layout.run_path's layout."""
    overrides = ["case=swimmer", "teacher=spdl", "teacher.epsilon=0", "runner.progress_bar=false"]
    seeds = ["seed=3,4"] if multirun else ["seed=3"]
    command = [sys.executable, "-m", "rmsprl", *(["-m"] if multirun else []), *overrides, *seeds]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0  # refused: teacher.epsilon=0, recorded where the run would be
    for seed in (3, 4) if multirun else (3,):
        where = layout.run_directory(
            tmp_path / "outputs", "swimmer", "spdl", "quick", seed, overrides
        )
        assert (where / layout.FAILURE_FILE).is_file(), result.stderr


@pytest.mark.parametrize("multirun", [False, True], ids=["run", "multirun"])
@pytest.mark.parametrize(
    ("override", "field"),
    [("seed=../../../../escaped/x", "seed"), ("+case.note=../../../../../escaped/y", "+case.note")],
    ids=["seed", "another-override"],
)
def test_an_override_cannot_move_the_run_out_of_its_root(tmp_path, override, field, multirun):
    """An override value with a '..' part is refused in one line naming it, and nothing is
    written where it points (nor a lock, .hydra/ or failure.json)."""
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    command = [sys.executable, "-m", "rmsprl", *(["-m"] if multirun else []), override]
    result = subprocess.run(command, cwd=work, capture_output=True, text=True, timeout=300)
    assert result.returncode == 2, result.stderr[-2000:]
    [line] = [line for line in result.stderr.splitlines() if "invalid config" in line]
    assert line.startswith(f"rmsprl: invalid config: {field}: '../") and "outside its root" in line
    assert "Traceback" not in result.stderr
    written = [p.relative_to(work) for p in tmp_path.rglob("*") if p.is_file()]
    assert written == ([Path("outputs/multirun.yaml")] if multirun else [])


# Values the app refuses before it imports torch, SB3, JAX or a MuJoCo env (issue 19): the
# schema's checks, which need no object built.
REFUSED_BEFORE_HEAVY_IMPORTS = [
    "runner.iterations=-3",
    "runner.n_step=0",
    "teacher.k_offset=-3",
    "teacher.epsilon=0",
    "evaluation.episodes=0",
    "learner.batch_size=0",
    "seed=-1",
    "case=halfcheetah runner.eval_every=0",
]
HEAVY_MODULES = ("torch", "stable_baselines3", "jax", "mujoco", "sklearn", "scipy.optimize")


def run_noting_heavy_imports(run_dir: Path, overrides: list[str], prelude: str = ""):
    """The app in a subprocess (after ``prelude``) that prints, at exit, which of
    :data:`HEAVY_MODULES` it imported (a refusal exits with code 2)."""
    script = (
        f"import atexit, sys\n{prelude}"
        f"heavy = {HEAVY_MODULES!r}\n"
        "atexit.register(lambda: print('imported:', [m for m in heavy if sys.modules.get(m)]))\n"
        f"sys.argv = ['rmsprl', 'hydra.run.dir={run_dir}', *{overrides!r}]\n"
        "from rmsprl.__main__ import cli\n"
        "cli()\n"
    )
    return subprocess.run(
        [sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("overrides", REFUSED_BEFORE_HEAVY_IMPORTS)
def test_a_bad_value_is_refused_before_the_heavy_imports(tmp_path, overrides):
    result = run_noting_heavy_imports(tmp_path / "run", overrides.split())
    output = result.stdout + result.stderr
    assert result.returncode == 2, output
    assert "invalid config: " in output
    assert "imported: []" in result.stdout, output


@pytest.mark.parametrize(
    ("learner", "target"),
    [
        ("sbx_sac", "rmsprl.learners.sbx_sac.SAC"),
        ("batched_sac", "rmsprl.learners.batched_sac.from_policy_kwargs"),
    ],
)
def test_a_learner_without_its_extra_is_refused_with_the_install_command(tmp_path, learner, target):
    """JAX and sbx made unimportable: one line naming the extra and the command that fits this
    checkout, before any heavy import."""
    hidden = "sys.modules.update(dict.fromkeys(['jax', 'sbx', 'flax', 'optax']))\n"
    result = run_noting_heavy_imports(tmp_path / "run", [f"learner={learner}"], prelude=hidden)
    assert result.returncode == 2, result.stdout + result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"rmsprl: invalid config: learner._target_: {target} needs the sbx ")
    assert line.endswith(
        f"install it: make install EXTRAS=dev,sbx (or pip install -e '.[sbx]') in {REPO}"
    )
    assert "imported: []" in result.stdout
    assert not (tmp_path / "run" / "metrics.csv").exists()


def test_the_install_command_of_a_wheel_is_pip_from_the_index(tmp_path):
    from rmsprl.extras import install_hint

    installed = tmp_path / "site-packages" / "rmsprl"
    installed.mkdir(parents=True)
    assert install_hint("sbx", installed) == "pip install 'rmsprl[sbx]'"


def hparams_of(run_dir: Path) -> tuple[dict, list[str]]:
    """The hparams entry of a run's TensorBoard events: its hyperparameters and metric tags."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from tensorboard.plugins.hparams import plugin_data_pb2

    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    content = events.PluginTagToContent("hparams")
    start = plugin_data_pb2.HParamsPluginData.FromString(content["_hparams_/session_start_info"])
    experiment = plugin_data_pb2.HParamsPluginData.FromString(content["_hparams_/experiment"])
    values = {}
    for key, value in start.session_start_info.hparams.items():
        kind = value.WhichOneof("kind")
        values[key] = getattr(value, kind)
    return values, [m.name.tag for m in experiment.experiment.metric_infos]


@pytest.mark.parametrize("learner", ["sac", "batched_sac"])
def test_a_finished_run_writes_its_hyperparameters_and_final_numbers_to_tensorboard(
    tmp_path, learner
):
    if learner == "batched_sac":
        pytest.importorskip("rmsprl.learners.batched_sac", exc_type=ImportError)
    run_dir = tmp_path / "run"
    result = run_app(*TINY, f"learner={learner}", "teacher.zeta=0.5", run_dir=run_dir)
    assert result.returncode == 0, result.stderr
    values, metrics = hparams_of(run_dir)
    assert values["teacher.zeta"] == 0.5 and values["seed"] == 1
    assert values["runner.n_step"] == 200 and values["env.product"] == 1  # a bool, as a number
    assert values["learner.policy_kwargs.net_arch"] == "[64, 64]"
    assert "curriculum/eval_success" in metrics and "curriculum/eval_return" in metrics
    # The run's own values and its choices only (TensorBoard filters by method); not the other
    # methods' and budgets' numbers the case holds, nor Hydra's keys.
    labels = {"method": "rm_sprl", "case": "two_door", "budget": "quick", "protocol": "published"}
    assert {k: values[k] for k in labels} == labels
    assert {k.split(".")[0] for k in values} - set(labels) <= {
        "teacher", "learner", "runner", "env", "evaluation", "mapping", "seed"
    }  # fmt: skip
    assert not [k for k in values if k.rsplit(".", 1)[-1].startswith("_")]


@pytest.mark.parametrize(
    ("learner", "message"),
    [
        ("sac", "learner.device: got 'cuda'; this machine has no CUDA device torch can use"),
        (
            "sbx_sac",
            "learner.device: got 'cuda'; rmsprl.learners.sbx_sac.SAC computes on JAX's platform",
        ),
    ],
)
def test_a_device_the_learner_cannot_use_is_refused_in_one_line(tmp_path, learner, message):
    """SB3 would fall back to the CPU without a word, the JAX learner ignore the setting."""
    import torch

    if learner == "sbx_sac":
        jax = pytest.importorskip("jax")
        usable = jax.default_backend() == "gpu"
    else:
        usable = torch.cuda.is_available()
    result = run_app(*TINY, f"learner={learner}", "learner.device=cuda", run_dir=tmp_path / "r")
    if usable:  # a machine with the device: the run computes there and says so
        assert result.returncode == 0, result.stderr
        provenance = json.loads((tmp_path / "r" / "provenance.json").read_text())
        assert "cuda" in provenance["device"] or "gpu" in provenance["device"]
        return
    assert result.returncode == 2, result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"rmsprl: invalid config: {message}"), line
    assert line.endswith("allowed: cpu, auto")
    assert not (tmp_path / "r" / "metrics.csv").exists()


def test_the_log_and_provenance_name_the_device_and_the_version(tmp_path):
    import importlib.metadata

    run_dir = tmp_path / "run"
    result = run_app(*TINY, "runner.iterations=1", run_dir=run_dir)
    assert result.returncode == 0, result.stderr
    version = importlib.metadata.version("rmsprl")
    provenance = json.loads((run_dir / "provenance.json").read_text())
    assert provenance["device"] == "cpu" and provenance["version"] == version
    assert f"1 iteration x 200 steps | device cpu | rmsprl {version} ->" in result.stdout


def test_hydras_flags_given_together_are_one_line():
    """``-m`` with ``--cfg``: Hydra's 13-line traceback, here one line saying what to do."""
    result = subprocess.run(
        [sys.executable, "-m", "rmsprl", "-m", "--cfg", "job", "seed=1,2"],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == 2, result.stdout + result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("rmsprl: -m and --cfg: one of --run, --multirun, --cfg, --info and ")
    assert "drop -m" in line and "Traceback" not in result.stdout
