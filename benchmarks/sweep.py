"""Throughput of the distributed engine: 1,000 runs of 2 s on 2 workers against the ideal.

Run ``.venv/bin/python benchmarks/sweep.py [--workers 2]`` (kernels cached: run any
``bimanual`` command once first). Prints a table and writes ``benchmarks/results/sweep.json``.

The sweep is ``configs/sweeps/benchmark.toml``: 100 seeded gain scales of pd-ff on the
paper's scenario, over 10 seeded human operators, 2 s each (2,000 ticks, 2 million in all).

- **Serial, one core**: ``SERIAL_RUNS`` of its runs in this process, one after the other, with
  nothing else: the single-core tick time (loop wall time per tick) and the single-core time
  per run (everything: the point's scenario, the operator, the loop, the metrics, the row).
- **Local default**: ``bimanual sweep``'s engine, a LocalCluster of ``--workers`` processes.
- **Started cluster**: the same sweep on a ``dask scheduler`` and ``--workers`` ``dask worker``
  processes started beside it (localhost).

For each: wall time of the sweep (workers warm), the parallel efficiency against the ideal
*single-core tick time x ticks / workers* (what the issue asks: only the ticks count as
work, so the per-run Python around them counts as loss) and against *single-core run time
x runs / workers* (the usual speed-up over the serial program), the Dask overhead per task
(worker time outside any batch, ``workers x wall - sum of batch times``, per task) and the
batch size. The load average of the machine before and after is recorded: on a shared
machine the efficiency is only as good as the cores the sweep gets.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from distributed import Client

from bimanual.experiments import cluster
from bimanual.experiments import sweep as sw

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "configs" / "sweeps" / "benchmark.toml"
OUT = ROOT / "benchmarks" / "results" / "sweep.json"
SERIAL_RUNS = 100  # a tenth of the sweep: ~2 s on one core


def serial(work: sw.Sweep) -> dict[str, float]:
    """Single-core tick time and run time, from the first ``SERIAL_RUNS`` jobs here."""
    sw.warm(sw.warm_scenarios(work))
    jobs = work.jobs()[:SERIAL_RUNS]
    start = time.perf_counter()
    result = sw.run_batch(work.base, jobs)
    wall = time.perf_counter() - start
    return {
        "runs": len(jobs),
        "ticks": result.ticks,
        "wall_s": wall,
        "tick_s": result.loop_s / result.ticks,
        "run_s": wall / len(jobs),
    }


def distributed_run(work: sw.Sweep, client: Client, workers: int) -> dict[str, Any]:
    """The whole sweep on ``client``'s cluster (warm): wall, ticks, batch time, tasks."""
    sw.warm_workers(work, client)
    batch = cluster.batch_size(work.n_runs, workers)
    results, timing = sw.run_sweep(work, client, batch)
    outcomes = sorted(set(results.column("outcome").to_pylist()))
    return {**timing, "runs": results.num_rows, "outcomes": outcomes}


def figures(run: dict[str, Any], base: dict[str, float], workers: int) -> dict[str, Any]:
    """Efficiencies and the per-task overhead of a distributed run."""
    ideal_ticks = base["tick_s"] * run["ticks"] / workers
    ideal_runs = base["run_s"] * run["runs"] / workers
    idle = workers * run["wall_s"] - run["worker_batch_s"]
    return {
        **run,
        "ideal_ticks_s": ideal_ticks,
        "efficiency_vs_ticks": ideal_ticks / run["wall_s"],
        "ideal_runs_s": ideal_runs,
        "efficiency_vs_serial_runs": ideal_runs / run["wall_s"],
        "overhead_per_task_s": idle / run["tasks"],
        "tick_s_in_workers": run["loop_s"] / run["ticks"],
    }


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def started_cluster(workers: int) -> tuple[str, list[subprocess.Popen[bytes]]]:
    """A ``dask scheduler`` and ``workers`` single-thread ``dask worker`` processes."""
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [
        subprocess.Popen(
            [
                dask,
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--dashboard-address",
                ":0",
            ],
            **quiet,
        )
    ]  # type: ignore[call-overload]
    address = f"tcp://127.0.0.1:{port}"
    for _ in range(workers):
        procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1"], **quiet))  # type: ignore[call-overload]
    return address, procs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    load_before = os.getloadavg()
    work = sw.load_sweep(SPEC)
    base = serial(work)
    rows: dict[str, Any] = {}
    with cluster.dask_client(args.workers) as client:
        rows["local default (LocalCluster)"] = figures(
            distributed_run(work, client, args.workers), base, args.workers
        )
    address, procs = started_cluster(args.workers)
    try:
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(args.workers, timeout=60)
            rows["started scheduler + workers"] = figures(
                distributed_run(work, client, args.workers), base, args.workers
            )
    finally:
        for p in procs:
            p.terminate()
            p.wait()
    result = {
        "sweep": str(SPEC.relative_to(ROOT)),
        "workers": args.workers,
        "serial": base,
        "runs": rows,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print(
        f"serial, one core: {base['tick_s'] * 1e6:.2f} us/tick, {base['run_s'] * 1e3:.2f} ms/run "
        f"({base['runs']} runs)"
    )
    print(
        "| engine | runs | wall [s] | ideal (ticks) [s] | eff. vs ticks | eff. vs serial runs "
        "| overhead/task [ms] | batch | tasks |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(
            f"| {name} | {r['runs']} | {r['wall_s']:.2f} | {r['ideal_ticks_s']:.2f} | "
            f"{r['efficiency_vs_ticks']:.0%} | {r['efficiency_vs_serial_runs']:.0%} | "
            f"{r['overhead_per_task_s'] * 1e3:.1f} | {r['batch_size']} | {r['tasks']} |"
        )
    print(
        f"load average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f} "
        f"({os.cpu_count()} cores); wrote {OUT.relative_to(ROOT)}"
    )


if __name__ == "__main__":
    main()
