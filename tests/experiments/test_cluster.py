"""A sweep on a real Dask cluster: a scheduler and two workers started as separate processes
(``dask scheduler``, ``dask worker``) on localhost. The results equal the local run's, a
killed worker's tasks run again elsewhere, and an unreachable scheduler is one line."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from distributed import Client

from bimanual.cli import main
from bimanual.experiments import cluster
from bimanual.experiments import sweep as sw

ROOT = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).with_name("dask"))

SPEC = f"""
name = "cluster test"
scenario = "{ROOT / "configs" / "paper.toml"}"
seed = 3
mode = "random"
draws = 12
operators = ["paper", "human-1..3"]
[set]
"controller.name" = "pd-ff"
"time.duration_s" = 1.2
[[param]]
key = "controller.kp0_nm_per_rad"
scale = true
low = 0.5
high = 4.0
log = true
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture
def two_workers(tmp_path: Path) -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    """A scheduler and two single-thread workers (no nanny: a killed one stays dead)."""
    address = f"tcp://127.0.0.1:{_free_port()}"
    port = address.rsplit(":", 1)[1]
    log = open(tmp_path / "cluster.log", "wb")  # noqa: SIM115 (closed below)
    scheduler = subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", port, "--dashboard-address", ":0"],
        stdout=log,
        stderr=log,
    )
    worker_args = ["--nthreads", "1", "--no-nanny", "--local-directory", str(tmp_path)]
    workers = [
        subprocess.Popen([DASK, "worker", address, *worker_args], stdout=log, stderr=log)
        for _ in range(2)
    ]
    try:
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in [*workers, scheduler]:
            _stop(p)
        log.close()


def test_a_sweep_on_a_started_cluster_equals_the_local_one_and_survives_a_killed_worker(
    tmp_path: Path, two_workers: tuple[str, list[subprocess.Popen[bytes]]]
) -> None:
    address, workers = two_workers
    spec = tmp_path / "sweep.toml"
    spec.write_text(SPEC)
    local = tmp_path / "local"
    assert main(["sweep", str(spec), "--out", str(local), "--workers", "2"]) == 0
    expected = sw.read_dataset(local / "runs")

    remote = tmp_path / "remote"
    assert main(["sweep", str(spec), "--out", str(remote), "--scheduler", address]) == 0
    assert sw.read_dataset(remote / "runs").equals(expected)
    assert json.loads((remote / "sweep.json").read_text())["timing"]["workers"] == 2

    # Kill one worker (SIGKILL) while it runs a batch: the scheduler runs it again elsewhere.
    work = sw.load_sweep(spec)
    killed: dict[str, int] = {}
    with Client(address) as client:
        sw.warm_workers(work, client)
        victim = workers[0]
        by_pid = client.run(os.getpid)
        target = next(a for a, pid in by_pid.items() if pid == victim.pid)

        def kill_when_busy(_n: int) -> None:
            if killed:
                return
            busy = client.processing().get(target, ())
            if busy:
                killed["tasks"] = len(busy)
                os.kill(victim.pid, signal.SIGKILL)

        results, _ = sw.run_sweep(work, client, 2, kill_when_busy)
        deadline = time.monotonic() + 10
        while len(client.nthreads()) > 1 and time.monotonic() < deadline:
            time.sleep(0.1)  # the scheduler notices the lost worker
        assert len(client.nthreads()) == 1
    assert killed.get("tasks", 0) >= 1  # it died holding work
    assert results.equals(sw.table(work, expected.to_pylist()))


def test_an_unreachable_scheduler_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "sweep.toml"
    spec.write_text(SPEC)
    address = f"tcp://127.0.0.1:{_free_port()}"  # nobody listens there
    argv = ["sweep", str(spec), "--scheduler", address, "--connect-timeout", "1"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--scheduler {address}: no Dask scheduler answered" in err


def test_batches_cover_the_work_in_order() -> None:
    assert cluster.batches(list(range(7)), 3) == [[0, 1, 2], [3, 4, 5], [6]]
    assert cluster.batch_size(1000, 2) == 32 and cluster.batch_size(5, 2) == 1
    assert cluster.batch_size(10**6, 2) == cluster.MAX_BATCH


def test_the_worker_environment_is_the_local_clusters_worker_config() -> None:
    """What docs/sweeps.md tells ``dask worker`` to use: dask reads it as WORKER_CONFIG."""
    import dask

    read = dask.config.collect_env(cluster.worker_environment())
    with dask.config.set(read):
        for key, value in cluster.WORKER_CONFIG.items():
            assert dask.config.get(key) == value, key
    with dask.config.set(cluster.WORKER_CONFIG):
        assert "MALLOC_TRIM_THRESHOLD_" not in _nanny_environment()


def _nanny_environment() -> dict[str, str]:
    from distributed.nanny import _get_env_variables

    return _get_env_variables("distributed.nanny.pre-spawn-environ")
