"""Throughput of the distributed engine: 1,000 runs of 2 s on 2 workers against the ideal.

Run ``.venv/bin/python benchmarks/sweep.py [--workers 2] [--repeats 3]`` (kernels cached: run
any ``bimanual`` command once first). Prints a table and writes
``benchmarks/results/sweep.json``.

The sweep is ``configs/sweeps/benchmark.toml``: 100 seeded gain scales of pd-ff on the
paper's scenario, over 10 seeded human operators, 2 s each (2,000 ticks, 2 million in all).

- **Serial, one core**: the runs of every ``SERIAL_STRIDE``-th point (every operator, points
  across the sweep's range) in this process, one after the other, with nothing else, after
  ``WARMUP_RUNS`` untimed ones: the single-core tick time (loop wall time per tick) and the
  single-core time per run (everything: the point's scenario, the operator, the loop, the
  metrics, the row).
  It is measured again right before every parallel run, and each parallel run is judged
  against the serial measurement next to it: on this shared machine the same batch's tick
  time wanders by 10-20% from one minute to the next (5.4-7.4 us seen for one batch).
- **Plain processes**: ``--workers`` processes started here, each running its share of the
  sweep's runs in one batch, no Dask, started together: what the cores give two processes at
  once, the hardware's share of the loss.
- **Local default**: ``bimanual sweep``'s engine, a LocalCluster of ``--workers`` processes,
  the batch size ``bimanual sweep`` chooses (:func:`bimanual.experiments.cluster.batch_size`).
- **Started cluster**: the same sweep on a ``dask scheduler`` and ``--workers`` ``dask worker``
  processes started beside it (localhost), with the workers' settings docs/sweeps.md gives
  (:func:`bimanual.experiments.cluster.worker_environment`, the local cluster's
  :data:`~bimanual.experiments.cluster.WORKER_CONFIG`).
- **Batch sizes**: the local default again with each batch size of ``--batches``, the
  measurement the default batch size is chosen from.

Each row is run ``--repeats`` times (workers warm), each run beside its own serial
measurement, and reports the run of median efficiency with every run's. Efficiency is against
the ideal *single-core tick time x ticks / workers* (what the issue asks: only the ticks count
as work, so the per-run Python around them counts as loss) and against *single-core run time x
runs / workers* (the usual speed-up over the serial program); also the Dask overhead per task
(worker time outside any batch, ``workers x wall - sum of batch times``, per task: the
scheduling, the transfers and the last batches' tail) and the
tick time inside the workers. The load average of the machine before and after is recorded:
on a shared machine the efficiency is only as good as the cores the sweep gets.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import socket
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from distributed import Client

from bimanual.experiments import cluster
from bimanual.experiments import sweep as sw

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "configs" / "sweeps" / "benchmark.toml"
OUT = ROOT / "benchmarks" / "results" / "sweep.json"
#: The serial sample: every ``SERIAL_STRIDE``-th point with all its operators (100 runs, ~1.3 s
#: on one core), so that its runs share their point's set-up as the sweep's batches do.
SERIAL_STRIDE = 10
WARMUP_RUNS = 20  # untimed, before each serial measurement
BARRIER_S = 8.0  # the plain processes start together this long after launch (imports, warm-up)


def serial(work: sw.Sweep) -> dict[str, float]:
    """Single-core tick time and run time, from the runs of every ``SERIAL_STRIDE``-th point."""
    sw.warm(sw.warm_scenarios(work))
    # A first batch in a process runs slower than the next (kernels loaded on first call,
    # buffers faulted in: 7.4 against 5.0 us a tick in one run), and the workers' first
    # batches are not timed either: one untimed batch first.
    sw.run_batch(work.base, work.jobs()[-WARMUP_RUNS:])
    jobs = [job for job in work.jobs() if job.point % SERIAL_STRIDE == 0]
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


def load(points: int | None) -> sw.Sweep:
    """The benchmark's sweep, or its first ``points`` points (a quick check of this script)."""
    work = sw.load_sweep(SPEC)
    return work if points is None else dataclasses.replace(work, points=work.points[:points])


def plain_part(part: int, parts: int, start_at: float, points: int | None) -> None:
    """One plain process's share (``--part``): warm, wait for ``start_at``, run, print JSON."""
    work = load(points)
    sw.warm(sw.warm_scenarios(work))
    sw.run_batch(work.base, work.jobs()[-WARMUP_RUNS:])  # untimed, as the serial row's
    jobs = cluster.batches(work.jobs(), -(-work.n_runs // parts))[part]
    time.sleep(max(0.0, start_at - time.time()))
    start = time.perf_counter()
    result = sw.run_batch(work.base, jobs)
    wall = time.perf_counter() - start
    print(json.dumps({"wall_s": wall, "ticks": result.ticks, "loop_s": result.loop_s}))


def plain_processes(work: sw.Sweep, workers: int, points: int | None) -> dict[str, Any]:
    """The sweep split over ``workers`` plain processes started together (no Dask)."""
    start_at = time.time() + BARRIER_S
    command = [sys.executable, __file__, "--part", "{i}", "--parts", str(workers)]
    command += [] if points is None else ["--points", str(points)]
    procs = [
        subprocess.Popen(
            [c.format(i=i) for c in command] + ["--start-at", repr(start_at)],
            stdout=subprocess.PIPE,
            text=True,
        )
        for i in range(workers)
    ]
    parts = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    return {
        "wall_s": max(p["wall_s"] for p in parts),
        "batch_size": -(-work.n_runs // workers),
        "tasks": workers,
        "ticks": sum(p["ticks"] for p in parts),
        "loop_s": sum(p["loop_s"] for p in parts),
        "worker_batch_s": sum(p["wall_s"] for p in parts),
        "runs": work.n_runs,
        "part_walls_s": [p["wall_s"] for p in parts],
    }


def distributed_run(work: sw.Sweep, client: Client, batch: int) -> dict[str, Any]:
    """The whole sweep on ``client``'s cluster (warm) in batches of ``batch``."""
    results, timing = sw.run_sweep(work, client, batch)
    outcomes = sorted(set(results.column("outcome").to_pylist()))
    return {**timing, "runs": results.num_rows, "outcomes": outcomes}


def paired(
    run: Callable[[], dict[str, Any]], work: sw.Sweep, repeats: int, workers: int
) -> dict[str, Any]:
    """``run()`` ``repeats`` times, each right after a serial measurement and judged against
    it (:func:`figures`): the run of median efficiency, with every run's wall time,
    efficiency and serial tick time."""
    runs = []
    for _ in range(repeats):
        base = serial(work)
        runs.append(figures(run(), base, workers))
    runs.sort(key=lambda r: r["efficiency_vs_ticks"])
    median = runs[(len(runs) - 1) // 2]
    return {
        **median,
        "walls_s": [r["wall_s"] for r in runs],
        "efficiencies_vs_ticks": [r["efficiency_vs_ticks"] for r in runs],
        "serial_ticks_s": [r["serial"]["tick_s"] for r in runs],
    }


def figures(run: dict[str, Any], base: dict[str, float], workers: int) -> dict[str, Any]:
    """Efficiencies and the per-task overhead of a distributed run."""
    ideal_ticks = base["tick_s"] * run["ticks"] / workers
    ideal_runs = base["run_s"] * run["runs"] / workers
    idle = workers * run["wall_s"] - run["worker_batch_s"]
    return {
        **run,
        "serial": base,
        "ideal_ticks_s": ideal_ticks,
        "efficiency_vs_ticks": ideal_ticks / run["wall_s"],
        "ideal_runs_s": ideal_runs,
        "efficiency_vs_serial_runs": ideal_runs / run["wall_s"],
        "overhead_per_task_s": idle / run["tasks"],
        "tick_s_in_workers": run["loop_s"] / run["ticks"],
        "batch_s_per_run": run["worker_batch_s"] / run["runs"],
    }


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def started_cluster(workers: int) -> tuple[str, list[subprocess.Popen[bytes]]]:
    """A ``dask scheduler`` and ``workers`` single-thread ``dask worker`` processes."""
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port)]
    commands = [[*scheduler, "--dashboard-address", ":0"]]
    commands += [[dask, "worker", address, "--nthreads", "1"] for _ in range(workers)]
    env = {**os.environ, **cluster.worker_environment()}  # the workers' settings of docs/sweeps.md
    procs = [
        subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        for c in commands
    ]
    return address, procs


def local_rows(work: sw.Sweep, args: argparse.Namespace) -> tuple[dict, dict]:
    """The local default (median of ``--repeats``) and one run of each ``--batches`` size."""
    default = cluster.batch_size(work.n_runs, args.workers)
    w = args.workers
    with cluster.dask_client(w) as client:
        sw.warm_workers(work, client)
        row = paired(lambda: distributed_run(work, client, default), work, args.repeats, w)
        scan = {
            b: paired(lambda b=b: distributed_run(work, client, b), work, 1, w)
            for b in args.batches
        }
    return row, scan


def started_row(work: sw.Sweep, args: argparse.Namespace) -> dict[str, Any]:
    """The sweep on a separately started scheduler and workers (median of ``--repeats``)."""
    address, procs = started_cluster(args.workers)
    try:
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(args.workers, timeout=60)
            sw.warm_workers(work, client)
            batch = cluster.batch_size(work.n_runs, args.workers)
            run = lambda: distributed_run(work, client, batch)  # noqa: E731
            return paired(run, work, args.repeats, args.workers)
    finally:
        for p in procs:
            p.terminate()
            p.wait()


def report(result: dict[str, Any]) -> None:
    """The table."""
    base = result["serial"]
    print(
        f"serial, one core: {base['tick_s'] * 1e6:.2f} us/tick, {base['run_s'] * 1e3:.2f} ms/run "
        f"(median of the rows' measurements, {base['runs']:.0f} runs each)"
    )
    print(
        "| engine | runs | wall [s] | serial tick [us] | ideal (ticks) [s] | eff. vs ticks "
        "(all runs) | eff. vs serial runs | tick in workers [us] | overhead/task [ms] | batch "
        "| tasks |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, r in result["runs"].items():
        effs = ", ".join(f"{e:.0%}" for e in r["efficiencies_vs_ticks"])
        print(
            f"| {name} | {r['runs']} | {r['wall_s']:.2f} | {r['serial']['tick_s'] * 1e6:.2f} | "
            f"{r['ideal_ticks_s']:.2f} | {r['efficiency_vs_ticks']:.0%} ({effs}) | "
            f"{r['efficiency_vs_serial_runs']:.0%} | {r['tick_s_in_workers'] * 1e6:.2f} | "
            f"{r['overhead_per_task_s'] * 1e3:.1f} | {r['batch_size']} | {r['tasks']} |"
        )
    print(
        f"load average before {result['load_average_before'][0]:.2f}, after "
        f"{result['load_average_after'][0]:.2f} ({os.cpu_count()} cores)"
    )


def parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3, help="runs of each engine (median)")
    parser.add_argument(
        "--batches",
        type=lambda s: [int(b) for b in s.split(",") if b],
        default=[4, 8, 16, 32, 64],
        help="batch sizes to scan on the local cluster, comma-separated ('' for none)",
    )
    parser.add_argument("--points", type=int, help=argparse.SUPPRESS)  # a quick check
    parser.add_argument("--part", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--parts", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--start-at", type=float, help=argparse.SUPPRESS)
    return parser.parse_args()


def main() -> None:
    args = parse()
    if args.part is not None:
        plain_part(args.part, args.parts, args.start_at, args.points)
        return
    load_before = os.getloadavg()
    work = load(args.points)
    w = args.workers
    plain = paired(lambda: plain_processes(work, w, args.points), work, args.repeats, w)
    local, scan = local_rows(work, args)
    started = started_row(work, args)
    rows = {
        "plain processes (no Dask)": plain,
        "local default (LocalCluster)": local,
        "started scheduler + workers": started,
        **{f"local, batches of {b}": r for b, r in scan.items()},
    }
    serials = [r["serial"] for r in rows.values()]
    base = {k: statistics.median(s[k] for s in serials) for k in serials[0]}
    result = {
        "sweep": str(SPEC.relative_to(ROOT)),
        "workers": w,
        "repeats": args.repeats,
        "serial": base,
        "serial_measurements": serials,  # each row's (its median run's) serial measurement
        "runs": rows,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "worker_config": cluster.WORKER_CONFIG,
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
    }
    if args.points is None:
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(result, indent=2) + "\n")
    report(result)
    if args.points is None:
        print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
