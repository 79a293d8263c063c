"""Experiment tracking (rmsprl/app/tracking.py, ``tracking=mlflow|wandb``): a run's config,
metrics.csv's columns per iteration and its final files, read back with MLflow's own client
(and W&B's offline run file); a resumed run continues its tracked run, each iteration logged
once; each seed of a seed group its own run, the seeds of a setting tagged alike."""

import json
import math
import struct
import sys
from pathlib import Path

import pytest
from conftest import TINY, compose_overrides, interrupt_after, resumable, run_app

from rmsprl.app import build, jobs
from rmsprl.rundir import layout
from rmsprl.rundir.planning import RESUME

mlflow = pytest.importorskip("mlflow")  # the tracking extra


@pytest.fixture
def store(tmp_path, monkeypatch):
    """A file store in tmp_path, named by MLFLOW_TRACKING_URI (for the app and this test)."""
    uri = (tmp_path / "store").as_uri()
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.setenv("MLFLOW_ALLOW_FILE_STORE", "true")
    return uri


def search(uri: str):
    """Every run of the rmsprl experiment in ``uri``, as mlflow.search_runs has them."""
    mlflow.set_tracking_uri(uri)
    try:
        return mlflow.search_runs(experiment_names=["rmsprl"])
    finally:
        mlflow.set_tracking_uri(None)


def only_run(uri: str) -> dict:
    """The one run of the rmsprl experiment in ``uri``, as a row of mlflow.search_runs."""
    runs = search(uri)
    assert len(runs) == 1, runs
    return runs.iloc[0].to_dict()


def history(uri: str, run_id: str, key: str) -> list[tuple[int, float]]:
    client = mlflow.MlflowClient(tracking_uri=uri)
    return sorted((m.step, m.value) for m in client.get_metric_history(run_id, key))


def numbers(run_dir: Path) -> list[dict]:
    return layout.read_rows(run_dir / layout.METRICS_FILE)


def test_a_tracked_run_is_in_mlflow_with_its_config_metrics_and_final_files(tmp_path, store):
    run_dir = tmp_path / "run"
    done = run_app(*TINY, "teacher=spdl", "seed=3", "tracking=mlflow", run_dir=run_dir)
    assert done.returncode == 0, done.stderr[-3000:]
    run = only_run(store)
    assert run["status"] == "FINISHED"
    for key, value in {"method": "spdl", "seed": "3", "case": "two_door", "budget": "quick",
                       "protocol": "published"}.items():  # fmt: skip
        assert run[f"params.{key}"] == value, key
    assert run["tags.setting"].startswith("two_door/spdl/quick")
    # The run's own resolved config, flattened: every scalar of run_config.yaml.
    config = layout.saved_config(run_dir)
    assert run["params.teacher.epsilon"] == str(config["teacher"]["epsilon"])
    assert run["params.runner.n_step"] == "200" and "params.tracking._target_" not in run
    rows = numbers(run_dir)
    last = rows[-1]
    assert run["metrics.eval_success"] == last["eval_success"]
    assert run["metrics.train_return"] == pytest.approx(last["train_return"])
    # Every metrics.csv column, one value per iteration where the row has one, step = iteration.
    for column in rows[0]:
        logged = history(store, run["run_id"], column)
        expected = {r["iteration"]: r[column] for r in rows if math.isfinite(r[column])}
        assert [s for s, _ in logged] == list(expected), column  # each iteration once
        assert dict(logged) == pytest.approx(expected), column
    assert [s for s, _ in history(store, run["run_id"], "eval_return")] == [2, 3]
    artifacts = Path(
        mlflow.artifacts.download_artifacts(run["artifact_uri"], dst_path=tmp_path / "a")
    )
    assert (artifacts / "teacher.json").read_bytes() == (run_dir / "teacher.json").read_bytes()
    assert (artifacts / "policy.zip").read_bytes() == (run_dir / "policy.zip").read_bytes()
    record = json.loads((run_dir / layout.TRACKING_FILE).read_text())
    assert record["mlflow"] == {"tracking_uri": store, "run_id": run["run_id"]}
    assert layout.TRACKING_FILE in layout.RUN_DIRECTORY_NAMES


def test_without_a_tracking_uri_the_store_is_a_file_store_under_the_run_root(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.setenv("MLFLOW_ALLOW_FILE_STORE", "true")
    root = tmp_path / "outputs"
    run_dir = layout.run_directory(root, "two_door", "rm_sprl", "quick", 1, TINY)
    # The run's path holds '=' and ',' (its overrides): quoted for Hydra's override parser.
    done = run_app(*TINY, "tracking=mlflow", run_dir=f"'{run_dir}'")
    assert done.returncode == 0, done.stderr[-3000:]
    run = only_run((root / "mlruns").as_uri())
    assert run["tags.setting"] == f"two_door/rm_sprl/quick/{run_dir.name}"
    assert sorted(p.name for p in root.iterdir()) == ["mlruns", "two_door"]


def test_tracking_changes_neither_the_runs_config_nor_its_directory():
    tracked, untracked = (compose_overrides(*TINY, f"tracking={t}") for t in ("mlflow", "none"))
    assert build.run_config(tracked) == build.run_config(untracked)
    assert "tracking" not in build.run_config(tracked)
    assert layout.override_suffix(["tracking=mlflow", "tracking.experiment=x", "seed=2"]) == ""


def _start(overrides: list[str], run_dir: Path):
    """A run of ``overrides`` as :func:`rmsprl.app.jobs.run` runs it: the runner, its plan and
    its tracked run (outside Hydra: the run root is the run directory's parent)."""
    cfg = compose_overrides(*overrides)
    run_dir.mkdir(parents=True, exist_ok=True)  # as the app's lock makes it
    runner = build.build_runner(cfg, run_dir)
    plan = runner.plan()
    return runner, plan, jobs.start_tracking(cfg, run_dir, plan)


def _interrupted_then_resumed(overrides: list[str], run_dir: Path, track_first: bool = True):
    """Run ``overrides`` until just after iteration 3's row (before its checkpoint: the resumed
    run computes iteration 3 again), then resume it to the end; the rows."""
    runner, plan, tracked = _start(overrides if track_first else [*overrides[:-1]], run_dir)
    with pytest.raises(KeyboardInterrupt):
        runner.run(plan, writers=[tracked.write, *interrupt_after(3)])
    tracked.end(failed=False)
    runner, plan, tracked = _start(overrides, run_dir)
    assert plan.kind == RESUME and plan.checkpoint.iteration == 2
    rows = runner.run(plan, writers=[tracked.write])
    tracked.finish(rows, run_dir)
    return rows


def test_a_resumed_run_continues_its_mlflow_run_each_iteration_logged_once(tmp_path, store):
    run_dir = tmp_path / "run"
    rows = _interrupted_then_resumed([*resumable(4), "tracking=mlflow"], run_dir)
    run = only_run(store)
    assert run["status"] == "FINISHED"
    assert history(store, run["run_id"], "iteration") == [(k, k) for k in (1, 2, 3, 4)]
    assert dict(history(store, run["run_id"], "train_return")) == pytest.approx(
        {r["iteration"]: r["train_return"] for r in rows}
    )


def test_a_run_started_untracked_is_tracked_whole_once_resumed_with_tracking(tmp_path, store):
    """The first part runs with tracking=none; the resumed part with tracking=mlflow (the same
    run: tracking is not part of its config) logs the checkpoint's rows first."""
    run_dir = tmp_path / "run"
    overrides = [*resumable(4), "tracking=mlflow"]
    rows = _interrupted_then_resumed(overrides, run_dir, track_first=False)
    run = only_run(store)
    assert history(store, run["run_id"], "iteration") == [(k, k) for k in (1, 2, 3, 4)]
    assert history(store, run["run_id"], "env_steps") == [
        (r["iteration"], r["env_steps"]) for r in rows
    ]


def test_tracking_mlflow_without_mlflow_is_refused_in_one_line_before_any_work(tmp_path):
    hide = tmp_path / "hide"
    hide.mkdir()
    # What an environment without the extra finds: no mlflow module.
    (hide / "sitecustomize.py").write_text("import sys\nsys.modules['mlflow'] = None\n")
    import os
    import subprocess

    from conftest import REPO

    run_dir = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "rmsprl", f"hydra.run.dir={run_dir}", *TINY, "tracking=mlflow"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(hide)},
    )
    assert done.returncode == 2, done.stderr[-2000:]
    [line] = done.stderr.strip().splitlines()
    assert line == (
        "rmsprl: invalid config: tracking: mlflow is not installed; install it: make install "
        f"EXTRAS=dev,tracking (or pip install -e '.[tracking]') in {REPO}; or tracking=none"
    )
    assert not (run_dir / layout.METRICS_FILE).exists()
    assert not (run_dir / layout.RUN_CONFIG_FILE).exists()


def test_each_seed_of_a_seed_group_is_its_own_mlflow_run_tagged_with_its_setting(tmp_path, store):
    pytest.importorskip("rmsprl.learners.batched_sac", exc_type=ImportError)  # the sbx extra
    import subprocess

    from conftest import REPO

    sweep = tmp_path / "sweep"
    command = [sys.executable, "-m", "rmsprl", "-m", *resumable(2), "learner=batched_sac",
               "hydra/launcher=seed_groups", "seed=1,2", f"hydra.sweep.dir={sweep}",
               "tracking=mlflow"]  # fmt: skip
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "launching 2 jobs as 1 groups" in done.stdout + done.stderr
    runs = search(store).sort_values("params.seed")
    assert list(runs["params.seed"]) == ["1", "2"] and set(runs.status) == {"FINISHED"}
    assert runs["tags.setting"].nunique() == 1 and "seed" not in runs["tags.setting"].iloc[0]
    for seed, run_id in zip((1, 2), runs.run_id, strict=True):
        (run_dir,) = sweep.glob(f"two_door/rm_sprl/quick/seed{seed}/*")
        rows = numbers(run_dir)
        assert dict(history(store, run_id, "train_return")) == pytest.approx(
            {r["iteration"]: r["train_return"] for r in rows}
        )
        assert (
            json.loads((run_dir / layout.TRACKING_FILE).read_text())["mlflow"]["run_id"] == run_id
        )


# ------------------------------------------------------------------------------- W&B, offline


def wandb_records(path: Path):
    """The records of a W&B run file (``run-<id>.wandb``): LevelDB's log format, 32 KiB
    blocks, each record a protobuf ``Record``, after a 7-byte header."""
    from wandb.proto import wandb_internal_pb2 as pb

    data = path.read_bytes()
    assert data[:4] == b":W&B"
    pos, block, pending = 7, 32768, b""
    while pos + 7 <= len(data):
        if block - pos % block < 7:  # the block's tail: padding
            pos += block - pos % block
            continue
        _, length, kind = struct.unpack("<IHB", data[pos : pos + 7])
        pending += data[pos + 7 : pos + 7 + length]
        pos += 7 + length
        if kind in (1, 4):  # a full record, or a record's last part
            record = pb.Record()
            record.ParseFromString(pending)
            pending = b""
            yield record


def test_wandb_runs_offline_under_the_run_root_and_a_resumed_run_continues_it(
    tmp_path, monkeypatch
):
    pytest.importorskip("wandb")
    monkeypatch.delenv("WANDB_MODE", raising=False)
    for name in ("WANDB_CACHE_DIR", "WANDB_CONFIG_DIR", "WANDB_DATA_DIR", "WANDB_ARTIFACT_DIR"):
        monkeypatch.setenv(name, str(tmp_path / "wandb-home" / name))
    monkeypatch.setenv("WANDB_SILENT", "true")
    run_dir = tmp_path / "run"
    rows = _interrupted_then_resumed([*resumable(4), "tracking=wandb"], run_dir)
    run_id = json.loads((run_dir / layout.TRACKING_FILE).read_text())["wandb"]["run_id"]
    files = sorted((tmp_path / "wandb").glob(f"offline-run-*-{run_id}*/run-{run_id}.wandb"))
    assert len(files) == 2  # the first part and the resumed one, one W&B run
    steps, logged, groups = [], {}, set()
    for path in files:
        for record in wandb_records(path):
            kind = record.WhichOneof("record_type")
            if kind == "run":
                assert record.run.run_id == run_id
                groups.add(record.run.run_group)
            elif kind == "history":
                items = {
                    i.key or "/".join(i.nested_key): json.loads(i.value_json)
                    for i in record.history.item
                }
                steps.append(record.history.step.num)
                logged[record.history.step.num] = items
    assert steps == [1, 2, 3, 4]  # offline, each iteration once
    assert groups == {"two_door/unknown/unknown"}  # outside Hydra: the config names the case
    for row in rows:
        assert logged[row["iteration"]]["train_return"] == pytest.approx(row["train_return"])
