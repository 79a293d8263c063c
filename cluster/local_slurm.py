"""A one-node Slurm cluster on this machine, for the tests of ``hydra/launcher=slurm``.

``python cluster/local_slurm.py up`` installs Debian's ``slurm-wlm``, ``munge``,
``mariadb-server`` and ``slurmdbd`` where they are missing, writes the configuration for this
machine under ``.slurm/`` (one node with its real CPUs and memory, one partition, free ports on
127.0.0.1, no cgroups), starts ``munged``, MariaDB, ``slurmdbd``, ``slurmctld`` and ``slurmd``
and waits until the node is idle. ``down`` stops exactly the processes ``up`` started (their
ids are in ``.slurm/pids.json``); ``status`` says which are alive. Clients find the cluster
through ``SLURM_CONF=.slurm/slurm.conf``.

Accounting goes through slurmdbd and MariaDB because Debian's ``sacct`` has no reader for the
job-completion log: without slurmdbd, ``sacct`` cannot list the jobs. The daemons run as root
(``SlurmUser=root``), which is what a test machine allows and a real cluster never does
(docs/cluster.md). Every wait is bounded; a failure is one line on stderr that names what did
not start and its log, and a non-zero exit.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import secrets
import shutil
import signal
import socket
import string
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
STATE = REPO / ".slurm"
LOGS = STATE / "logs"
PIDS = STATE / "pids.json"
SLURM_CONF = STATE / "slurm.conf"
PARTITION = "debug"
MUNGE_SOCKET = "/run/munge/munge.socket.2"
PACKAGES = ("slurm-wlm", "munge", "mariadb-server", "slurmdbd")
# Bounded waits, in seconds.
START_TIMEOUT = 60
IDLE_TIMEOUT = 120
STOP_TIMEOUT = 20
INSTALL_TIMEOUT = 900

log = logging.getLogger("local_slurm")


class ClusterError(RuntimeError):
    """The cluster did not come up (or go down): the message is the one line a user sees."""


def _env() -> dict[str, str]:
    return {**os.environ, "SLURM_CONF": str(SLURM_CONF)}


def _run(cmd: list[str], timeout: float = 30, check: bool = True) -> subprocess.CompletedProcess:
    try:
        result = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, env=_env(), check=False
        )
    except subprocess.TimeoutExpired as err:
        raise ClusterError(f"{cmd[0]} did not answer within {timeout:.0f} s") from err
    if check and result.returncode != 0:
        last = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["no output"]
        raise ClusterError(f"{' '.join(cmd[:3])} failed: {last[0]}")
    return result


def alive(pid: int) -> bool:
    """Whether ``pid`` runs: present in /proc and not a zombie (PID 1 may not reap here)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def _wait(what: str, ready: Callable[[], bool], timeout: float, logfile: Path) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if ready():
            return
        time.sleep(0.5)
    raise ClusterError(f"{what} did not start within {timeout:.0f} s (log: {logfile})")


def install_missing() -> None:
    """apt-get install the packages of :data:`PACKAGES` that dpkg does not know as installed."""
    missing = [p for p in PACKAGES if _run(["dpkg", "-s", p], check=False).returncode != 0]
    if not missing:
        return
    log.info("installing %s", " ".join(missing))
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (
        ["apt-get", "update", "-qq"],
        ["apt-get", "install", "-y", "-qq", "--no-install-recommends", *missing],
    ):
        try:
            result = subprocess.run(
                cmd, capture_output=True, text=True, timeout=INSTALL_TIMEOUT, env=env
            )
        except subprocess.TimeoutExpired as err:
            what = " ".join(cmd[:2])
            raise ClusterError(f"{what} did not finish in {INSTALL_TIMEOUT} s") from err
        if result.returncode != 0:
            last = result.stderr.strip().splitlines()[-1:] or ["no output"]
            raise ClusterError(f"{' '.join(cmd[:2])} failed: {last[0]}")


def free_ports(n: int) -> list[int]:
    """``n`` distinct TCP ports free on 127.0.0.1 now."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def listening(port: int) -> Callable[[], bool]:
    def ready() -> bool:
        with socket.socket() as s:
            s.settimeout(1)
            return s.connect_ex(("127.0.0.1", port)) == 0

    return ready


def node_resources() -> tuple[str, int, int]:
    """This machine's node name, CPUs and memory in MB, as slurmd sees them."""
    fields = dict(f.split("=", 1) for f in _run(["slurmd", "-C"]).stdout.split() if "=" in f)
    cpus = int(fields.get("CPUs", os.cpu_count() or 1))
    memory = int(fields.get("RealMemory", 1024))
    return fields.get("NodeName", socket.gethostname().split(".")[0]), cpus, memory


def write_configs(values: dict[str, str]) -> None:
    """Fill the templates of cluster/ with ``values`` into .slurm/."""
    for name, mode in (("slurm.conf", 0o644), ("slurmdbd.conf", 0o600), ("my.cnf", 0o644)):
        text = string.Template((HERE / f"{name}.in").read_text()).substitute(values)
        path = STATE / name
        path.write_text(text)
        path.chmod(mode)


def _start(name: str, cmd: list[str], pids: dict[str, int]) -> subprocess.Popen:
    out = (LOGS / f"{name}.out").open("ab")
    proc = subprocess.Popen(
        cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=_env(),
        start_new_session=True,
    )  # fmt: skip
    pids[name] = proc.pid
    PIDS.write_text(json.dumps(pids))
    return proc


def _started(name: str, proc: subprocess.Popen, ready: Callable[[], bool], logfile: Path) -> None:
    def check() -> bool:
        if proc.poll() is not None:
            raise ClusterError(f"{name} exited with status {proc.returncode} (log: {logfile})")
        return ready()

    _wait(name, check, START_TIMEOUT, logfile)


def munge_answers() -> bool:
    """Whether a munged answers on :data:`MUNGE_SOCKET` (a credential it encodes decodes)."""
    if not Path(MUNGE_SOCKET).exists():
        return False
    try:
        cred = subprocess.run(["munge", "-n", "-S", MUNGE_SOCKET], capture_output=True, timeout=5)
        back = subprocess.run(
            ["unmunge", "-S", MUNGE_SOCKET], input=cred.stdout, capture_output=True, timeout=5
        )
    except subprocess.TimeoutExpired:
        return False
    return cred.returncode == 0 and back.returncode == 0


def start_munged(pids: dict[str, int]) -> None:
    """Start munged on the default socket with a fresh key, unless one answers there already
    (a machine's own munged: the cluster's daemons and clients then share it).

    The default socket, because slurmctld's connection to slurmdbd ignores ``AuthInfo``'s
    socket in this Slurm (22.05)."""
    if munge_answers():
        log.info("using the munged that answers on %s", MUNGE_SOCKET)
        return
    munge = STATE / "munge"
    munge.chmod(0o700)
    key = munge / "munge.key"
    key.write_bytes(secrets.token_bytes(1024))
    key.chmod(0o400)
    Path(MUNGE_SOCKET).parent.mkdir(parents=True, exist_ok=True)
    proc = _start(
        "munged",
        ["munged", "--foreground", "--force", f"--key-file={key}", f"--socket={MUNGE_SOCKET}",
         f"--pid-file={munge}/munged.pid", f"--seed-file={munge}/munge.seed",
         f"--log-file={LOGS}/munged.log"],
        pids,
    )  # fmt: skip
    _started("munged", proc, munge_answers, LOGS / "munged.log")


def up() -> None:
    """Install what is missing, configure, start the daemons and wait until the node is idle."""
    if PIDS.exists() and any(alive(p) for p in json.loads(PIDS.read_text()).values()):
        if _node_state() == "idle":
            log.info("the cluster is already up (SLURM_CONF=%s)", SLURM_CONF)
            return
        raise ClusterError(f"a cluster of {PIDS} is half up: run `make slurm-down` first")
    install_missing()
    for d in ("ctld", "slurmd", "munge", "mysql"):
        shutil.rmtree(STATE / d, ignore_errors=True)
    for d in (LOGS, STATE / "ctld", STATE / "slurmd", STATE / "munge"):
        d.mkdir(parents=True, exist_ok=True)
    node, cpus, memory = node_resources()
    ctld_port, slurmd_port, dbd_port, db_port = free_ports(4)
    values = {
        "node": node,
        "cpus": str(cpus),
        "memory_mb": str(memory),
        "partition": PARTITION,
        "ctld_port": str(ctld_port),
        "slurmd_port": str(slurmd_port),
        "dbd_port": str(dbd_port),
        "db_port": str(db_port),
        "db_password": secrets.token_hex(16),
        "munge_socket": MUNGE_SOCKET,
        "state": str(STATE),
        "logs": str(LOGS),
    }
    write_configs(values)
    pids: dict[str, int] = {}
    PIDS.write_text(json.dumps(pids))

    start_munged(pids)

    cnf = STATE / "my.cnf"
    _run(
        ["mariadb-install-db", f"--defaults-file={cnf}", "--auth-root-authentication-method=socket",
         "--skip-test-db"],
        timeout=START_TIMEOUT,
    )  # fmt: skip
    proc = _start("mariadbd", ["mariadbd", f"--defaults-file={cnf}"], pids)
    _started("mariadbd", proc, listening(db_port), LOGS / "mysqld.log")
    sql = (
        "CREATE DATABASE IF NOT EXISTS slurm_acct_db;"
        f"CREATE USER 'slurm'@'127.0.0.1' IDENTIFIED BY '{values['db_password']}';"
        "GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"
    )
    _run(["mariadb", f"--socket={STATE}/mysql.sock", "-uroot", "-e", sql])

    proc = _start("slurmdbd", ["slurmdbd", "-D"], pids)
    _started("slurmdbd", proc, listening(dbd_port), LOGS / "slurmdbd.log")
    _run(["sacctmgr", "-i", "add", "cluster", "rmsprl"], check=False)

    proc = _start("slurmctld", ["slurmctld", "-D", "-i", "-f", str(SLURM_CONF)], pids)
    _started("slurmctld", proc, listening(ctld_port), LOGS / "slurmctld.log")
    proc = _start("slurmd", ["slurmd", "-D", "-f", str(SLURM_CONF)], pids)
    _started("slurmd", proc, lambda: _node_state() == "idle", LOGS / "slurmd.log")
    log.info("the cluster is up: node %s (%d CPUs, %d MB); SLURM_CONF=%s", node, cpus, memory,
             SLURM_CONF)  # fmt: skip


def _node_state() -> str:
    result = _run(["sinfo", "-h", "-N", "-o", "%T"], timeout=10, check=False)
    return result.stdout.strip().rstrip("*~#") if result.returncode == 0 else ""


def down() -> None:
    """Cancel the cluster's jobs, then stop the processes ``up`` started, newest first."""
    if not PIDS.exists():
        log.info("no cluster to stop (%s is absent)", PIDS)
        return
    pids: dict[str, int] = json.loads(PIDS.read_text())
    if alive(pids.get("slurmctld", -1)):
        jobs = _run(["squeue", "-h", "-o", "%A"], timeout=10, check=False).stdout.split()
        if jobs:
            _run(["scancel", *jobs], timeout=10, check=False)
    stuck = []
    for name, pid in reversed(list(pids.items())):
        if not alive(pid):
            continue
        os.kill(pid, signal.SIGTERM)
        deadline = time.monotonic() + STOP_TIMEOUT
        while alive(pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        if alive(pid):
            os.kill(pid, signal.SIGKILL)
            time.sleep(0.5)
        if alive(pid):
            stuck.append(f"{name} ({pid})")
    if stuck:
        raise ClusterError(f"could not stop {', '.join(stuck)}")
    PIDS.unlink()
    log.info("the cluster is down")


def status() -> int:
    """Log each daemon's pid and whether it runs, and the node's state; 0 when all run."""
    pids = json.loads(PIDS.read_text()) if PIDS.exists() else {}
    for name, pid in pids.items():
        log.info("%-9s %7d %s", name, pid, "running" if alive(pid) else "stopped")
    running = bool(pids) and all(alive(p) for p in pids.values())
    log.info("node: %s", _node_state() if running else "no cluster")
    return 0 if running else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=["up", "down", "status"])
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="local_slurm: %(message)s")
    try:
        if args.command == "status":
            return status()
        up() if args.command == "up" else down()
    except ClusterError as err:
        print(f"local_slurm {args.command}: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
