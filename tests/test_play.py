"""``rmsprl-play`` (issue 19): a trained policy rolled out on the run's own env and contexts,
from a finished run or a checkpoint, with a video, for every case and learner."""

import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO, TINY, run_app
from PIL import Image

from rmsprl.app import play
from rmsprl.envs.mujoco_base import FLAG_COLOURS
from rmsprl.rundir.layout import read_metrics

EVALUATED = [o for o in TINY if not o.startswith(("runner.eval_every", "evaluation.episodes"))]
EVALUATED += ["runner.eval_every=1", "evaluation.episodes=3", "evaluation.deterministic=true"]


@pytest.fixture(scope="module")
def two_door_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("play") / "run"
    result = run_app(*EVALUATED, run_dir=run_dir)
    assert result.returncode == 0, result.stderr
    return run_dir


def rollout(path, episodes, deterministic=True):
    run_dir, checkpoint = play.locate(path)
    cfg = play.read_config(run_dir)
    env = play.make_env(cfg.env)
    policy = play.load_policy(cfg, run_dir, checkpoint, env, deterministic)
    contexts = play.contexts_to_play(cfg, env.unwrapped.context_space, episodes, None)
    return play.play(env, policy, contexts, cfg.case.gamma, cfg.evaluation.seed)


def test_the_final_policy_replays_the_runs_final_evaluation(two_door_run):
    """The run's evaluation contexts, reset seeds, discount and policy: the same numbers."""
    episodes = rollout(two_door_run, episodes=3)
    last = read_metrics(two_door_run / "metrics.csv").iloc[-1]
    assert np.mean([e.discounted_return for e in episodes]) == pytest.approx(last.eval_return)
    assert np.mean([e.success for e in episodes]) == last.eval_success


def test_the_final_checkpoint_holds_the_final_policy(two_door_run):
    (final,) = (two_door_run / "checkpoints").iterdir()
    from_zip = rollout(two_door_run, episodes=3)
    from_checkpoint = rollout(final, episodes=3)
    assert [e.steps for e in from_checkpoint] == [e.steps for e in from_zip]
    assert [e.discounted_return for e in from_checkpoint] == [e.discounted_return for e in from_zip]


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "rmsprl.app.play", *map(str, args)],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


@pytest.mark.parametrize("case", ["two_door", "swimmer", "halfcheetah"])
def test_every_case_plays_and_records_a_gif_with_its_context_drawn(tmp_path, case):
    run_dir = tmp_path / "run"
    assert run_app(*EVALUATED, f"case={case}", "env.max_episode_steps=20", run_dir=run_dir
                   ).returncode == 0  # fmt: skip
    gif = tmp_path / "episodes.gif"
    result = cli(run_dir, "--episodes", "2", "--video", gif)
    assert result.returncode == 0, result.stderr
    lines = [ln for ln in result.stdout.splitlines() + result.stderr.splitlines()]
    assert sum(ln.startswith("episode ") for ln in lines) == 2
    assert any(ln.startswith("2 episodes: success ") for ln in lines)
    image = Image.open(gif)
    steps = sum(int(ln.rsplit("|", 1)[1].split()[0]) for ln in lines if ln.startswith("episode "))
    assert image.n_frames == steps + 2  # each episode's first frame and one per step


@pytest.mark.parametrize(
    ("env_id", "context"),
    [("rmsprl/Swimmer-v0", [-0.3, 1.5]), ("rmsprl/HalfCheetah-v0", [0.5, 2.0, 3.5])],
)
def test_a_mujoco_render_draws_the_flags(env_id, context):
    """Flag 1 (red, FLAG_COLOURS[0]) stands near the start, in view of the first frame."""
    import gymnasium as gym

    assert FLAG_COLOURS[0][0] > 0.5 > max(FLAG_COLOURS[0][1:3])
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0, options={"context": np.array(context)})
    frame = env.render().astype(int)
    env.close()
    red = (
        (frame[..., 0] > 60)
        & (frame[..., 0] > 2 * frame[..., 1])
        & (frame[..., 0] > 2 * frame[..., 2])
    )
    assert red.sum() > 20


def test_a_seed_groups_checkpoint_plays(tmp_path):
    pytest.importorskip("rmsprl.learners.batched_sac", exc_type=ImportError)
    run_dir = tmp_path / "run"
    assert run_app(*EVALUATED, "learner=batched_sac", run_dir=run_dir).returncode == 0
    (final,) = (run_dir / "checkpoints").iterdir()
    from_zip = rollout(run_dir, episodes=3)
    from_checkpoint = rollout(final, episodes=3)
    assert [e.steps for e in from_checkpoint] == [e.steps for e in from_zip]
    last = read_metrics(run_dir / "metrics.csv").iloc[-1]
    assert np.mean([e.discounted_return for e in from_zip]) == pytest.approx(last.eval_return)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["{tmp}"], "run dir: {tmp} holds no run (no run_config.yaml); allowed: a run directory"),
        (["{run}", "--context", "9", "9"], "--context: got [9.0, 9.0]; allowed: 2 numbers within"),
        (["{run}", "--video", "{tmp}/x.avi"], "--video: got '{tmp}/x.avi'; allowed: a .gif or"),
        (["{run}", "--episodes", "0"], "--episodes: got 0; allowed: 1 to 10000 with --context"),
        (
            ["{run}", "--episodes", "100000000", "--context", "0", "0"],
            "--episodes: got 100000000; allowed: 1 to 10000 with --context",
        ),
        (["{run}", "--episodes", "4"], "--episodes: got 4; allowed: 1 to 3, the run's evaluation"),
        (["{run}", "--context", "nan", "nan"], "--context: got [nan, nan]; allowed: 2 numbers"),
        (["{run}", "--video", "{tmp}/x.gif", "--fps", "nan"], "--fps: got nan; allowed: a number"),
        (["{run}", "--video", "{tmp}/x.gif", "--fps", "-5"], "--fps: got -5.0; allowed: a number"),
        (
            ["{run}", "--video", "{run}/metrics.csv/x.gif"],
            "--video: got '{run}/metrics.csv/x.gif'; allowed: a file path in a directory",
        ),
    ],
)
def test_bad_requests_get_one_line(tmp_path, two_door_run, args, message):
    fill = {"tmp": tmp_path, "run": two_door_run}
    result = cli(*(a.format(**fill) for a in args))
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [f"rmsprl-play: {message.format(**fill)}"] or (
        result.stderr.startswith(f"rmsprl-play: {message.format(**fill)}")
    )
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda text: "evil: !!python/object/apply:os.system ['touch {tmp}/ran']\n" + text,
            "run_config.yaml is unreadable (could not determine a constructor for the tag",
        ),
        (
            lambda text: text.replace("id: rmsprl/TwoDoor-v0", "id: ${{oc.env:HOME}}"),
            "run_config.yaml holds an interpolation at env.id",
        ),
        (
            lambda text: text.replace(
                "id: rmsprl/TwoDoor-v0",
                "id: {{_target_: gymnasium.envs.registration.EnvSpec, id: Evil-v0, entry_point: "
                "'os:system', kwargs: {{command: 'touch {tmp}/ran'}}}}",
            ),
            "holds an env rmsprl does not make: env.id: got {'_target_': 'gymnasium.envs",
        ),
        (
            lambda text: text.replace("id: rmsprl/TwoDoor-v0", "id: CartPole-v1"),
            "holds an env rmsprl does not make: env.id: got 'CartPole-v1'; allowed: one of",
        ),
        (
            lambda text: text.replace(
                "  action_map:", "  evil:\n    _target_: os.getcwd\n  action_map:"
            ),
            "env.evil: got a node with a _target_; allowed: plain values",
        ),
    ],
    ids=["python-tag", "interpolation", "entry-point-loader", "foreign-env-id", "nested-target"],
)
def test_a_tampered_run_config_is_refused_in_one_line_and_runs_nothing(
    tmp_path, two_door_run, edit, message
):
    import shutil

    run_dir = tmp_path / "run"
    shutil.copytree(two_door_run, run_dir)
    config = run_dir / "run_config.yaml"
    assert "id: rmsprl/TwoDoor-v0" in config.read_text()
    config.write_text(edit(config.read_text()).format(tmp=tmp_path))
    result = cli(str(run_dir))
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"rmsprl-play: run dir: {config} ") and message in line
    assert not (tmp_path / "ran").exists()


def test_only_the_frames_kept_are_rendered(tmp_path, two_door_run):
    """--frame-every 3: a third of the frames, and only those rendered (a HalfCheetah frame
    costs about as much as 20 steps)."""
    run_dir, checkpoint = play.locate(two_door_run)
    cfg = play.read_config(run_dir)
    env = play.make_env(cfg.env, render_mode="rgb_array")
    rendered = []
    render = env.render
    env.render = lambda: rendered.append(1) or render()
    policy = play.load_policy(cfg, run_dir, checkpoint, env, True)
    contexts = play.contexts_to_play(cfg, env.unwrapped.context_space, 2, None)
    video = play.VideoWriter(tmp_path / "x.gif", fps=10, every=3)
    episodes = play.play(env, policy, contexts, cfg.case.gamma, cfg.evaluation.seed, video.add)
    frames = sum(e.steps + 1 for e in episodes)  # each episode's first frame and one per step
    assert len(video.frames) == len(rendered) == -(-frames // 3)


def test_a_mujoco_video_without_off_screen_gl_is_one_line_naming_the_packages(tmp_path):
    """EGL's library made unimportable (as on a machine without libegl1): one line naming
    MUJOCO_GL and the Debian packages, before any episode; no video."""
    import os

    run_dir = tmp_path / "run"
    result = run_app(*EVALUATED, "case=swimmer", "env.max_episode_steps=20", run_dir=run_dir)
    assert result.returncode == 0, result.stderr
    hide = tmp_path / "no_egl"
    hide.mkdir()
    (hide / "sitecustomize.py").write_text("import sys\nsys.modules['OpenGL.EGL'] = None\n")
    done = subprocess.run(
        [sys.executable, "-m", "rmsprl.app.play", str(run_dir), "--video", str(tmp_path / "x.gif")],
        cwd=REPO, capture_output=True, text=True, timeout=300,
        env={**os.environ, "PYTHONPATH": str(hide), "MUJOCO_GL": "egl"},
    )  # fmt: skip
    assert done.returncode == 2, done.stdout + done.stderr
    [line] = done.stderr.strip().splitlines()
    assert line.startswith(
        "rmsprl-play: --video: MuJoCo cannot render off screen with MUJOCO_GL=egl"
    )
    assert "install libegl1 libegl-mesa0 libgl1-mesa-dri (Debian)" in line
    assert "episode 1" not in done.stdout + done.stderr
    assert not (tmp_path / "x.gif").exists()
