"""Against a live one-node Slurm (``make slurm-test`` starts it, cluster/local_slurm.py): a
sweep's jobs, a seed group as one job, a job requeued, one that reaches its time limit, one
cancelled, and the tuner with its trials as Slurm jobs, killed and continued. Nothing is mocked;
every run is a quick-budget run of a few iterations."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest
from conftest import metrics_rows, run_sweep, sweep_command
from test_sweeps import ONE_VALUE
from test_tuning import TINY_TUNING

from rmsprl.analysis.sweep_report import main as report

pytestmark = pytest.mark.slurm

REPO = Path(__file__).resolve().parent.parent
SLURM_CONF = Path(os.environ.get("SLURM_CONF", REPO / ".slurm" / "slurm.conf"))

# One setting of the two-door RM-guided SPRL sweep, each dimension fixed by a one-value sweep.
SETTING = [
    *(
        f"{k}=choice({v})"
        for k, v in (ONE_VALUE | {"teacher.epsilon": "0.05", "teacher.zeta": "0.96"}).items()
    ),
    "runner.n_step=choice(200)",
    "runner.progress_bar=false",
    "evaluation.episodes=4",
    "learner.learning_starts=100",
]
SHORT = [*SETTING, "runner.iterations=2", "runner.eval_every=1"]
# The preempted runs: long enough to be interrupted after a checkpoint, compared with the
# first rows of one uninterrupted run of LONG iterations (a run's rows do not depend on how
# many iterations follow, tests/test_resume.py). LONG iterations take about 150 s here (0.35 s
# each), more than one 2-minute allocation can hold.
LONG = 400
# The cancelled and the requeued run. scancel's and scontrol requeue's SIGTERM is logged and
# ignored by submitit's handler, and Slurm kills the job KillWait (10 s, cluster/slurm.conf.in)
# later: a run with less than that left can finish in the meantime, and the sweep succeeds
# without the interruption it tests (a run of 30 iterations did so in CI, cancelled once and
# requeued once: here a run cancelled at iteration 3 went on to iteration 25 before it was
# killed). INTERRUPTED iterations take about 50 s here, several times KillWait.
INTERRUPTED = 150
EVERY = ["runner.eval_every=10"]
SLURM = ["hydra/launcher=slurm", "hydra.launcher.timeout_min=10", "hydra.launcher.mem_gb=1"]


@pytest.fixture(scope="module", autouse=True)
def cluster():
    """The cluster ``make slurm-up`` started: its config for every Slurm command here."""
    if not SLURM_CONF.is_file():
        pytest.fail(f"no cluster: {SLURM_CONF} is missing (make slurm-test starts one)")
    os.environ["SLURM_CONF"] = str(SLURM_CONF)
    nodes = slurm("sinfo", "-h", "-o", "%T").split()
    assert nodes and all(n.startswith(("idle", "mix", "alloc")) for n in nodes), nodes


def slurm(*cmd: str) -> str:
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=30, check=True)
    return result.stdout


def start_sweep(sweep_dir: Path, *overrides: str) -> subprocess.Popen:
    return subprocess.Popen(
        sweep_command(sweep_dir, *overrides),
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def job_dirs(sweep_dir: Path) -> dict[str, Path]:
    """The sweep's run directories by name."""
    return {p.parent.name: p.parent for p in sweep_dir.glob("*/metrics.csv")}


def slurm_jobs(sweep_dir: Path) -> list[str]:
    """The Slurm job ids of the sweep's runs: submitit's folders of submitted callables
    (``<array>_<task>``, or ``<job>`` for a job alone)."""
    return sorted(p.parent.name for p in (sweep_dir / ".submitit").glob("*/*_submitted.pkl"))


def states(job: str, duplicates: bool = False) -> list[str]:
    """``job``'s states in Slurm's accounting (``duplicates``: its requeued runs too)."""
    out = slurm(
        "sacct", "-X", "-n", "-P", "-o", "State", "-j", job, *(["-D"] if duplicates else [])
    )
    return [line.split()[0] for line in out.splitlines() if line.strip()]  # "CANCELLED by 0"


def accounted(jobs: list[str], state: str, timeout: float = 60) -> dict[str, list[str]]:
    """Each job's accounted states once every job's last one is ``state`` (bounded wait)."""
    deadline = time.monotonic() + timeout
    while True:
        found = {j: states(j) for j in jobs}
        if all(s and s[-1] == state for s in found.values()) or time.monotonic() > deadline:
            return found
        time.sleep(1)


def wait_for(what: str, ready, timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        assert time.monotonic() < deadline, f"{what}: not within {timeout} s"
        time.sleep(1)


def checkpointed(sweep_dir: Path, iteration: int):
    """Whether a run of the sweep holds a checkpoint of ``iteration`` or later."""

    def ready() -> bool:
        done = [int(p.name.split("_")[1]) for p in sweep_dir.glob("*/checkpoints/iteration_*")]
        return bool(done) and max(done) >= iteration

    return ready


def finish_releasing(proc: subprocess.Popen, timeout: float = 600) -> str:
    """Wait for the sweeping process ``proc``, releasing each requeued job Slurm holds
    (a requeued job waits about 2.5 minutes before it may start again); its output."""
    deadline = time.monotonic() + timeout
    while proc.poll() is None:
        assert time.monotonic() < deadline, f"the sweep did not end within {timeout} s"
        for job in slurm("squeue", "-h", "-t", "PD", "-o", "%i").split():
            subprocess.run(
                ["scontrol", "update", f"JobId={job}", "StartTime=now"],
                capture_output=True,
                timeout=30,
            )
        time.sleep(2)
    return proc.stdout.read()


def finished_with_the_same_rows(on_slurm: Path, local: Path) -> None:
    """The two sweeps ran the same three jobs, each Slurm one finished with the local rows."""
    runs, expected = job_dirs(on_slurm), job_dirs(local)
    assert len(runs) == 3 and runs.keys() == expected.keys()
    for name, run in runs.items():
        assert (run / "finished.json").is_file()
        assert metrics_rows(run) == metrics_rows(expected[name])


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> list[dict]:
    """The rows of the uninterrupted run of LONG iterations, with the local launcher."""
    sweep_dir = tmp_path_factory.mktemp("reference")
    result = run_sweep(sweep_dir, *SETTING, *EVERY, "seed=1", f"runner.iterations={LONG}")
    assert result.returncode == 0, result.stderr[-3000:]
    [run] = job_dirs(sweep_dir).values()
    return metrics_rows(run)


def test_a_three_seed_sweep_runs_as_three_jobs_with_the_local_launchers_rows(tmp_path, capsys):
    on_slurm, local = tmp_path / "slurm", tmp_path / "local"
    result = run_sweep(on_slurm, *SHORT, "seed=1,2,3", *SLURM)
    assert result.returncode == 0, result.stderr[-3000:]
    assert run_sweep(local, *SHORT, "seed=1,2,3").returncode == 0
    finished_with_the_same_rows(on_slurm, local)
    jobs = slurm_jobs(on_slurm)
    assert len(jobs) == 3
    assert accounted(jobs, "COMPLETED") == {j: ["COMPLETED"] for j in jobs}
    assert report([str(on_slurm)]) == 0
    assert "3 jobs, 3 finished, 0 failed, 0 incomplete" in capsys.readouterr().out


def test_a_seed_group_is_one_slurm_job(tmp_path):
    on_slurm, local = tmp_path / "slurm", tmp_path / "local"
    group = [*SHORT, "seed=1,2,3", "learner=batched_sac"]
    result = run_sweep(
        on_slurm, *group, "hydra/launcher=seed_groups_slurm", *SLURM[1:], "hydra.launcher.mem_gb=2"
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert run_sweep(local, *group, "hydra/launcher=seed_groups").returncode == 0
    finished_with_the_same_rows(on_slurm, local)
    [job] = slurm_jobs(on_slurm)  # the three seeds in one job
    assert accounted([job], "COMPLETED") == {job: ["COMPLETED"]}


def test_a_requeued_job_resumes_from_its_checkpoint_to_the_uninterrupted_rows(tmp_path, reference):
    sweep_dir = tmp_path / "sweep"
    overrides = [*SETTING, *EVERY, "seed=1", f"runner.iterations={INTERRUPTED}", *SLURM]
    proc = start_sweep(sweep_dir, *overrides)
    wait_for("a checkpoint", checkpointed(sweep_dir, 3))
    [job] = slurm_jobs(sweep_dir)
    slurm("scontrol", "requeue", job)
    out = finish_releasing(proc)
    assert proc.returncode == 0, out[-3000:]
    [run] = job_dirs(sweep_dir).values()
    assert "resuming from" in (run / "rmsprl.log").read_text()
    assert metrics_rows(run) == reference[:INTERRUPTED]
    assert "REQUEUED" in states(job, duplicates=True)
    assert accounted([job], "COMPLETED")[job][-1] == "COMPLETED"


def test_a_job_at_its_time_limit_is_requeued_by_submitit_and_resumes(tmp_path, reference):
    """A 2-minute limit, submitit's USR2 30 s before it (Slurm sends it up to a minute
    earlier, so an allocation may hold as little as 20 s of training): the run of LONG
    iterations needs two or more allocations, at most ten."""
    sweep_dir = tmp_path / "sweep"
    proc = start_sweep(
        sweep_dir,
        *SETTING,
        *EVERY,
        "seed=1",
        f"runner.iterations={LONG}",
        *SLURM,
        "hydra.launcher.timeout_min=2",
        "hydra.launcher.signal_delay_s=30",
        "hydra.launcher.max_num_timeout=10",
    )
    out = finish_releasing(proc, timeout=1500)
    assert proc.returncode == 0, out[-3000:]
    [job] = slurm_jobs(sweep_dir)
    log = "".join(p.read_text() for p in (sweep_dir / ".submitit" / job).glob("*_log.*"))
    assert "Caught signal SIGUSR2" in log and "timed-out" in log, (
        f"no time limit reached: {LONG} iterations fit in one allocation on this machine"
    )
    assert "Requeued job" in log
    [run] = job_dirs(sweep_dir).values()
    assert "resuming from" in (run / "rmsprl.log").read_text()
    assert metrics_rows(run) == reference


def test_a_cancelled_job_is_reported_incomplete_and_a_rerun_finishes_it(
    tmp_path, reference, capsys
):
    sweep_dir = tmp_path / "sweep"
    overrides = [*SETTING, *EVERY, "seed=1", f"runner.iterations={INTERRUPTED}", *SLURM]
    proc = start_sweep(sweep_dir, *overrides)
    wait_for("a checkpoint", checkpointed(sweep_dir, 3))
    [job] = slurm_jobs(sweep_dir)
    slurm("scancel", job)
    out = finish_releasing(proc)
    assert proc.returncode != 0, out[-3000:]  # the sweep says a job did not finish
    assert accounted([job], "CANCELLED")[job][-1] == "CANCELLED"
    assert report([str(sweep_dir)]) == 2  # nothing finished to rank yet
    printed = capsys.readouterr().out
    assert "1 jobs, 0 finished, 0 failed, 1 incomplete" in printed, printed
    assert "incomplete: " in printed
    again = run_sweep(sweep_dir, *overrides)
    assert again.returncode == 0, again.stderr[-3000:]
    [run] = job_dirs(sweep_dir).values()
    assert "resuming from" in (run / "rmsprl.log").read_text()
    assert metrics_rows(run) == reference[:INTERRUPTED]
    assert report([str(sweep_dir)]) == 0
    assert "1 jobs, 1 finished, 0 failed, 0 incomplete" in capsys.readouterr().out


TUNING = ["hydra/sweeper=tpe", *TINY_TUNING, "runner.progress_bar=false"]


def test_the_tuners_trials_run_as_slurm_jobs_and_the_study_survives_a_killed_sweeper(tmp_path):
    """The study (SQLite) is written by the sweeping process only; its trials are Slurm jobs."""
    sweep_dir = tmp_path / "tuned"
    proc = start_sweep(sweep_dir, *TUNING, "hydra.sweeper.n_trials=3", *SLURM)
    wait_for("a finished rung", lambda: any(sweep_dir.glob("*/checkpoints/iteration_000002")))
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    killed_jobs = set(slurm_jobs(sweep_dir))
    again = run_sweep(sweep_dir, *TUNING, "hydra.sweeper.n_trials=3", *SLURM)
    assert again.returncode == 0, again.stderr[-3000:]
    trials = pd.read_csv(sweep_dir / "tuning" / "two_door_rm_sprl" / "trials.csv")
    assert trials.trial.tolist() == [0, 1, 2]  # the same study, continued
    assert set(trials.state) <= {"complete", "pruned"}
    jobs = slurm_jobs(sweep_dir)
    assert set(jobs) > killed_jobs  # the continued study's runs ran as Slurm jobs too
    new = [j for j in jobs if j not in killed_jobs]
    assert all(s[-1] == "COMPLETED" for s in accounted(new, "COMPLETED").values())
    assert (sweep_dir / "tuning.db").is_file()
