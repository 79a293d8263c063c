"""Seed groups (loop/seed_group.py, learner=batched_sac): each seed's run directory is a single
run's, a seed learns the same alone and in any group, and a group resumes exactly."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, compose_overrides, interrupt_after, metrics_rows, resumable, strace

pytest.importorskip("rmsprl.learners.batched_sac", exc_type=ImportError)  # the sbx extra

from rmsprl.app.build import build_group, build_runner  # noqa: E402
from rmsprl.rundir import layout  # noqa: E402
from rmsprl.rundir.checkpoint import latest_checkpoint  # noqa: E402
from rmsprl.rundir.layout import CHECKPOINTS_DIR, METRICS_FILE, read_metrics  # noqa: E402

GROUP = [*resumable(4), "learner=batched_sac"]


def configs(seeds, *extra, iterations=4):
    group = [*resumable(iterations), "learner=batched_sac"]
    return [compose_overrides(*group, *extra, f"seed={s}") for s in seeds]


def run_group(seeds, root: Path, *extra, writers=None, iterations=4):
    dirs = [root / f"seed{s}" for s in seeds]
    group = build_group(configs(seeds, *extra, iterations=iterations), dirs)
    if writers is not None:
        group.runs[0].writers.extend(writers)
    group.run_all()
    return dirs


def test_a_seed_learns_the_same_alone_and_in_a_group(tmp_path):
    """seed_axis=map (the default): seed 2 alone and seed 2 among 1, 2, 3 give the same rows,
    and two groups of the same seeds the same everything."""
    alone = run_group([2], tmp_path / "alone")
    among = run_group([1, 2, 3], tmp_path / "among")
    again = run_group([1, 2, 3], tmp_path / "again")
    assert metrics_rows(alone[0]) == metrics_rows(among[1])
    # Not only the rows: the weights and the replay buffer, bit for bit (issue 40's 1e-7).
    from stable_baselines3 import SAC

    weights = [SAC.load(d / "policy.zip").policy.state_dict() for d in (alone[0], among[1])]
    assert all(weights[0][k].equal(weights[1][k]) for k in weights[0])
    final = [latest_checkpoint(d) for d in (alone[0], among[1])]
    for name in ("learner.zip", "replay_buffer.pkl"):
        assert (final[0] / name).read_bytes() == (final[1] / name).read_bytes(), name
    for first, second in zip(among, again, strict=True):
        assert metrics_rows(first) == metrics_rows(second)
    assert metrics_rows(among[0]) != metrics_rows(among[1])  # the seeds are not copies
    rows = read_metrics(among[1] / METRICS_FILE)
    assert [int(r) for r in rows["iteration"]] == [1, 2, 3, 4]
    assert [int(s) for s in rows["env_steps"]] == [203, 406, 609, 812]
    assert np.isfinite(rows["eval_success"][[1, 3]]).all()  # evaluated every 2 and at the end


@pytest.mark.parametrize("teacher", ["rm_sprl", "default"])
def test_envs_stepped_as_arrays_give_the_runs_of_envs_stepped_one_by_one(
    tmp_path, monkeypatch, teacher
):
    """The two-door envs of a group stepped as one array (rmsprl/loop/lockstep.py) and each on
    its own: the same rows, teachers and final learner states, with episodes that end at walls,
    at the goal's machine states and at the time limit; product observations or not."""
    from rmsprl.envs import batch as batch_module
    from rmsprl.envs.two_door_batch import TwoDoorBatch
    from rmsprl.loop.lockstep import LockstepEnvs

    extra = [f"teacher={teacher}", "env.max_episode_steps=60"]
    group = build_group(configs([1, 2], *extra), [tmp_path / "x1", tmp_path / "x2"])
    wrappers = [r.train_env for r in group.runs]
    for w in wrappers:
        w.reset(seed=0)
    assert isinstance(LockstepEnvs(wrappers, np.zeros((2, 1)))._batch, TwoDoorBatch)
    arrays = run_group([1, 2], tmp_path / "arrays", *extra)
    monkeypatch.setattr(batch_module, "VECTORISED", {})
    each = run_group([1, 2], tmp_path / "each", *extra)
    for a, b in zip(arrays, each, strict=True):
        assert metrics_rows(a) == metrics_rows(b)
        assert (a / "teacher.json").read_text() == (b / "teacher.json").read_text()
        for part in ("learner.zip", "replay_buffer.pkl"):  # .npz contents
            states = [np.load(latest_checkpoint(d) / part) for d in (a, b)]
            assert states[0].files == states[1].files
            for name in states[0].files:
                assert np.array_equal(states[0][name], states[1][name]), name
    rows = read_metrics(arrays[0] / METRICS_FILE)
    assert rows["n_episodes"].sum() > 812 / 60  # some episodes shorter than the time limit


@pytest.mark.parametrize(
    "teacher",
    ["default", "default_star", "goal_gan", "alp_gmm", "spdl", "intermediate_sprl",
     "rm_sprl_published"],
)  # fmt: skip
def test_every_teacher_of_figure_2_runs_in_a_group(tmp_path, teacher):
    """Figure 2's runs as seed groups: each teacher's seed 2 gives the same rows alone and in a
    group (rm_sprl is the test above), with its evaluations."""
    alone = run_group([2], tmp_path / "alone", f"teacher={teacher}")
    among = run_group([1, 2], tmp_path / "among", f"teacher={teacher}")
    assert metrics_rows(alone[0]) == metrics_rows(among[1])
    rows = read_metrics(among[1] / METRICS_FILE)
    assert len(rows) == 4 and np.isfinite(rows["eval_success"][[1, 3]]).all()


def test_the_run_directory_is_a_single_runs(tmp_path):
    """Same files, same metrics columns, a policy.zip that SB3 loads, and the group's runner
    recorded in run_config.yaml; only the final checkpoint left once finished."""
    from stable_baselines3 import SAC

    single = tmp_path / "single"
    build_runner(compose_overrides(*resumable(4)), single).run()
    (seeded,) = run_group([1], tmp_path / "group")
    assert sorted(p.name for p in seeded.iterdir()) == sorted(p.name for p in single.iterdir())
    assert (seeded / "metrics.csv").read_text().splitlines()[0] == (
        (single / "metrics.csv").read_text().splitlines()[0]
    )
    assert sorted(os.listdir(seeded / CHECKPOINTS_DIR)) == ["iteration_000004"]  # the final one
    assert "rmsprl.loop.seed_group.SeedGroupRunner" in (seeded / "run_config.yaml").read_text()
    model = SAC.load(seeded / "policy.zip", device="cpu")
    obs = model.observation_space.sample()
    action, _ = model.predict(obs, deterministic=True)
    assert model.action_space.contains(action.astype(model.action_space.dtype))
    teacher = json.loads((seeded / "teacher.json").read_text())
    assert teacher == json.loads((seeded / "teacher.json").read_text()) and teacher


def test_an_interrupted_group_resumes_to_the_same_rows(tmp_path):
    reference = run_group([1, 2], tmp_path / "reference")
    with pytest.raises(KeyboardInterrupt):
        run_group([1, 2], tmp_path / "resumed", writers=interrupt_after(3))
    resumed = [tmp_path / "resumed" / f"seed{s}" for s in (1, 2)]
    # Interrupted after seed 1's row of iteration 3: both seeds' newest checkpoint is 2.
    for run_dir in resumed:
        names = sorted(p.name for p in (run_dir / CHECKPOINTS_DIR).iterdir())
        assert names == ["iteration_000001", "iteration_000002"]
    run_group([1, 2], tmp_path / "resumed")
    for first, second in zip(reference, resumed, strict=True):
        assert metrics_rows(first) == metrics_rows(second)
        assert sorted(os.listdir(second / CHECKPOINTS_DIR)) == ["iteration_000004"]


def test_a_group_resumes_exactly_from_an_iteration_that_ends_on_a_gradient_step(tmp_path):
    """Iteration 5 ends at step 1015, which also completes a 5-step rollout: its row comes
    before that rollout's gradient step (SB3's order), its checkpoint after it, so a group
    resumed from it takes the step once and gives the uninterrupted group's rows."""
    reference = run_group([1, 2], tmp_path / "reference", iterations=6)
    with pytest.raises(KeyboardInterrupt):
        run_group([1, 2], tmp_path / "resumed", writers=interrupt_after(6), iterations=6)
    resumed = [tmp_path / "resumed" / f"seed{s}" for s in (1, 2)]
    assert latest_checkpoint(resumed[0]).name == "iteration_000005"
    run_group([1, 2], tmp_path / "resumed", iterations=6)
    for first, second in zip(reference, resumed, strict=True):
        assert metrics_rows(first) == metrics_rows(second)


def test_a_finished_group_grows_to_the_rows_of_a_longer_group(tmp_path):
    longer = [*resumable(6), "learner=batched_sac"]
    dirs = [tmp_path / "grown" / f"seed{s}" for s in (1, 2)]
    build_group(configs([1, 2]), dirs).run_all()
    grown = build_group([compose_overrides(*longer, f"seed={s}") for s in (1, 2)], dirs)
    grown.run_all()
    straight = [tmp_path / "straight" / f"seed{s}" for s in (1, 2)]
    build_group([compose_overrides(*longer, f"seed={s}") for s in (1, 2)], straight).run_all()
    for a, b in zip(dirs, straight, strict=True):
        assert len(metrics_rows(a)) == 6 and metrics_rows(a) == metrics_rows(b)


def test_seeds_at_different_iterations_resume_together_or_apart(tmp_path):
    """Seeds whose newest checkpoint is one iteration ahead join the others from the one before
    when they still have it (seed 1), and run as a group of their own when they do not
    (seed 3); the rows are those of the uninterrupted group."""

    reference = run_group([1, 2, 3], tmp_path / "reference")
    with pytest.raises(KeyboardInterrupt):
        run_group([1, 2, 3], tmp_path / "resumed", writers=interrupt_after(4))
    resumed = [tmp_path / "resumed" / f"seed{s}" for s in (1, 2, 3)]
    # Seed 2 as if the kill came before its newest checkpoint was written.
    shutil.rmtree(resumed[1] / CHECKPOINTS_DIR / "iteration_000003")
    shutil.rmtree(resumed[2] / CHECKPOINTS_DIR / "iteration_000002")
    run_group([1, 2, 3], tmp_path / "resumed")
    for first, second in zip(reference, resumed, strict=True):
        assert metrics_rows(first) == metrics_rows(second)


def test_a_group_refuses_bad_input_before_writing(tmp_path):
    from rmsprl.errors import ConfigError

    with pytest.raises(ConfigError, match="learner.batch_size"):
        configs_ = configs([1], "learner.batch_size=0")
        build_group(configs_, [tmp_path / "seed1"])
    assert not (tmp_path / "seed1").exists()
    cfgs = [*configs([1]), *configs([2], "teacher.epsilon=0.1")]
    with pytest.raises(ConfigError, match="seed 2's config differs"):
        build_group(cfgs, [tmp_path / "a", tmp_path / "b"])


def test_the_driver_is_the_runner_class_the_config_names(tmp_path):
    """One place chooses the driver (``runner._target_``, set by learner=batched_sac): both
    drivers are Runners of one run directory, the class says whether seeds are grouped, and
    nothing else asks which it is."""
    from rmsprl.app.build import groups_seeds
    from rmsprl.errors import ConfigError
    from rmsprl.loop.driver import Runner
    from rmsprl.loop.runner import CurriculumRunner
    from rmsprl.loop.seed_group import SeedGroupRunner

    single_cfg, grouped_cfg = compose_overrides(*resumable(2)), compose_overrides(*GROUP)
    single = build_runner(single_cfg, tmp_path / "single")
    grouped = build_runner(grouped_cfg, tmp_path / "grouped")
    assert type(single) is CurriculumRunner and type(grouped) is SeedGroupRunner
    assert isinstance(single, Runner) and isinstance(grouped, Runner)
    assert (groups_seeds(single_cfg), groups_seeds(grouped_cfg)) == (False, True)
    assert single.plan().kind == grouped.plan().kind == "fresh"
    with pytest.raises(ConfigError, match=r"runner._target_.*CurriculumRunner runs one seed"):
        build_group([single_cfg], [tmp_path / "refused"])
    two = build_group(configs([1, 2]), [tmp_path / "s1", tmp_path / "s2"])
    with pytest.raises(ConfigError, match="holds 2 seeds; plan_all and run_all"):
        two.plan()
    assert [p.kind for p in two.plan_all()] == ["fresh", "fresh"]
    assert not any((tmp_path / d).exists() for d in ("single", "grouped", "refused", "s1", "s2"))


# ------------------------------------------------------------------ hydra/launcher=seed_groups

LAUNCH = [o for o in resumable(6) if o != "runner.progress_bar=false"] + [
    "runner.progress_bar=false",
    "learner=batched_sac",
]


def multirun(sweep_dir: Path, seeds: str, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "rmsprl",
        "-m",
        *LAUNCH,
        f"seed={seeds}",
        f"hydra.sweep.dir={sweep_dir}",
        *extra,
    ]


def seed_dirs(sweep_dir: Path) -> dict[int, Path]:
    """The run directory of each seed of a multirun (``<case>/<teacher>/<budget>/seed<N>/…``)."""
    found = {}
    for path in sweep_dir.glob("two_door/rm_sprl/quick/seed*/*"):
        found[int(path.parent.name.removeprefix("seed"))] = path
    return found


def launch(*args: str) -> subprocess.CompletedProcess:
    done = subprocess.run(list(args), cwd=REPO, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def test_seed_groups_launcher_matches_runs_one_by_one(tmp_path):
    """The same multirun through hydra/launcher=seed_groups (one group of three) and through
    Hydra's basic launcher (three groups of one): the same directories, the same rows; each
    seed's log has its own seed's lines only."""
    grouped = launch(*multirun(tmp_path / "grouped", "1,2,3", "hydra/launcher=seed_groups"))
    assert "launching 3 jobs as 1 groups" in grouped.stdout + grouped.stderr
    launch(*multirun(tmp_path / "basic", "1,2,3"))
    grouped_dirs, basic_dirs = seed_dirs(tmp_path / "grouped"), seed_dirs(tmp_path / "basic")
    assert sorted(grouped_dirs) == sorted(basic_dirs) == [1, 2, 3]
    for seed in (1, 2, 3):
        assert grouped_dirs[seed].name == basic_dirs[seed].name
        assert metrics_rows(grouped_dirs[seed]) == metrics_rows(basic_dirs[seed])
        log_text = (grouped_dirs[seed] / "rmsprl.log").read_text()
        assert f"seed {seed} | iter    6/6" in log_text
        assert not any(f"seed {other} | iter" in log_text for other in {1, 2, 3} - {seed})


def test_a_ten_seed_group_resumes_after_sigkill_to_the_same_rows(tmp_path):
    command = multirun(tmp_path / "killed", "range(1,11)", "hydra/launcher=seed_groups")
    launch(*multirun(tmp_path / "reference", "range(1,11)", "hydra/launcher=seed_groups"))
    reference = seed_dirs(tmp_path / "reference")
    proc = subprocess.Popen(command, cwd=REPO, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    killed_dirs: dict[int, Path] = {}
    while proc.poll() is None and time.time() < deadline:
        killed_dirs = seed_dirs(tmp_path / "killed")
        last = killed_dirs.get(10)
        if last is not None and latest_checkpoint(last) is not None:
            time.sleep(0.2)  # into the next iteration
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the group ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(metrics_rows(killed_dirs[1])) < 6, "the group finished before it could be killed"
    resumed = launch(*command)
    assert "resuming seeds [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]" in resumed.stdout + resumed.stderr
    for seed in range(1, 11):
        assert metrics_rows(killed_dirs[seed]) == metrics_rows(reference[seed])


def test_a_refused_seed_fails_alone(tmp_path):
    """Seed 2's directory holds a run of another config: seed 2 is refused in one line and its
    directory left as it was; seed 1 runs."""
    launch(*multirun(tmp_path, "2", "teacher.epsilon=0.1"))
    (other,) = seed_dirs(tmp_path).values()
    before = (other / "metrics.csv").read_bytes()
    target = other.parent / other.name.replace(",teacher.epsilon=0.1", "")
    shutil.copytree(other, target)
    shutil.rmtree(other)
    before_config = (target / "run_config.yaml").read_bytes()
    done = subprocess.run(
        multirun(tmp_path, "1,2", "hydra/launcher=seed_groups"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=900,
    )
    output = done.stdout + done.stderr
    assert "cannot resume" in output or "teacher.epsilon: 0.1 there, 0.05 here" in output, output
    assert (target / "metrics.csv").read_bytes() == before
    assert (target / "run_config.yaml").read_bytes() == before_config
    finished = seed_dirs(tmp_path)[1]
    assert len(metrics_rows(finished)) == 6


def test_a_single_batched_run_resumes_like_a_single_run(tmp_path):
    """``python -m rmsprl learner=batched_sac`` is a group of one with the single runner's
    interface: interrupted after iteration 2's row, resumed, the rows of an uninterrupted run."""
    from conftest import resumed_after_interruption

    reference = build_runner(compose_overrides(*GROUP), tmp_path / "reference")
    reference.run()
    resumed_after_interruption(GROUP, tmp_path / "resumed", 2)
    assert metrics_rows(tmp_path / "resumed") == metrics_rows(tmp_path / "reference")


def test_a_seed_asked_for_twice_runs_once_and_does_not_wait_on_itself(tmp_path):
    """``seed=1,1``: one run directory, so its two jobs are two groups, one after the other
    (in one group the second would wait on the first's lock for ever)."""
    done = launch(*multirun(tmp_path, "1,1", "hydra/launcher=seed_groups"))
    (run_dir,) = seed_dirs(tmp_path).values()
    assert len(metrics_rows(run_dir)) == 6
    assert "finished" in done.stdout + done.stderr


def test_a_full_disk_at_one_seeds_final_checkpoint_fails_that_seed_alone(tmp_path):
    """Seed 1 finishes (its marker written); then seed 2's final checkpoint hits a full disk.
    Seed 1 stays finished, its job completed and no failure recorded; seed 2 failed, in one
    line naming its file, and resumes to the whole run."""
    from rmsprl.rundir.layout import FINISHED, run_status

    command = multirun(tmp_path, "1,2", "hydra/launcher=seed_groups")
    seed2 = layout.run_directory(
        tmp_path, "two_door", "rm_sprl", "quick", 2, [o for o in LAUNCH if "=" in o]
    )
    final = seed2 / "checkpoints" / ".incomplete-iteration_000006" / "state.pkl"
    done = subprocess.run(
        [*strace("write", "error=ENOSPC", final), *command],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=900,
    )
    dirs = seed_dirs(tmp_path)
    assert dirs[2] == seed2, dirs
    output = done.stdout + done.stderr
    assert "No space left on device" in output, output[-3000:]
    status = {s: run_status(d, read_metrics(d / "metrics.csv"))[0] for s, d in dirs.items()}
    assert status == {1: FINISHED, 2: "failed"}
    assert not (dirs[1] / "failure.json").exists() and (dirs[2] / "failure.json").exists()
    reference = metrics_rows(dirs[1])
    launch(*command)  # seed 2 resumes from its last checkpoint; seed 1 is found finished
    assert len(metrics_rows(dirs[2])) == 6 and metrics_rows(dirs[1]) == reference
    # Seed 2 finished alone after its group's failed final save: what the uninterrupted group
    # gave it, bit for bit (issue 40 item 6), its rows, weights and replay buffer.
    launch(*multirun(tmp_path / "whole", "1,2", "hydra/launcher=seed_groups"))
    whole = seed_dirs(tmp_path / "whole")
    assert metrics_rows(dirs[2]) == metrics_rows(whole[2])
    assert metrics_rows(dirs[1]) == metrics_rows(whole[1])
    for name in ("learner.zip", "replay_buffer.pkl"):
        finals = [latest_checkpoint(d) / name for d in (dirs[2], whole[2])]
        assert finals[0].read_bytes() == finals[1].read_bytes(), name


def _children(pid: int) -> list[int]:
    """Every child of ``pid``, whichever of its threads started it."""
    return [
        int(child)
        for task in Path(f"/proc/{pid}/task").iterdir()
        for child in (task / "children").read_text().split()
    ]


def _running(pid: int) -> bool:
    """Alive and not a zombie (an orphan's parent may never reap it)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_killed_parallel_sweep_leaves_no_worker_training(tmp_path):
    """``hydra.launcher.n_jobs=2``: the sweep's process SIGKILLed while both groups train, its
    workers stop within seconds instead of training on to the end as orphans."""
    command = [
        *multirun(tmp_path, "1", "hydra/launcher=seed_groups", "hydra.launcher.n_jobs=2"),
        "teacher.epsilon=0.05,0.1",
        "runner.iterations=400",
    ]
    sweep = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 600
        while len(list(tmp_path.rglob("checkpoints/iteration_*"))) < 2:
            assert sweep.poll() is None and time.monotonic() < deadline, sweep.stderr.read()
            time.sleep(1)
        workers = _children(sweep.pid)
        assert workers
    finally:
        sweep.kill()
        sweep.wait()
    deadline = time.monotonic() + 30
    while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.5)
    alive = [pid for pid in workers if _running(pid)]
    for pid in alive:
        os.kill(pid, signal.SIGKILL)
    assert alive == []


def test_a_groups_bad_learner_setting_is_refused_before_its_start_in_one_line(tmp_path):
    """``case.sac.net_arch=[0]`` in a seed group: refused for each seed, naming the key the
    user wrote, before any start line, provenance or metadata; the sweep ends in one line."""
    done = subprocess.run(
        multirun(tmp_path, "1,2", "hydra/launcher=seed_groups", "case.sac.net_arch=[0]"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=900,
    )
    output = done.stdout + done.stderr
    assert done.returncode == 1, output[-3000:]
    refusal = "invalid config: case.sac.net_arch: must be a list of layer widths"
    assert output.count(refusal) == 3  # each seed's line, and the sweep's last
    assert "Traceback" not in output and "learner.net_arch" not in output
    assert done.stderr.strip().splitlines()[-1].startswith("rmsprl: a job of the multirun failed")
    assert " -> " not in output  # no start line
    for run_dir in seed_dirs(tmp_path).values():
        assert not (run_dir / "provenance.json").exists()
        assert json.loads((run_dir / "failure.json").read_text())["exit_code"] == 2
