"""``bimanual sweep``: a grid or random draw over scenario keys on the Dask cluster."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from bimanual.arguments import add_backend_arguments
from bimanual.commands.tune import engine_of
from bimanual.experiments import cluster
from bimanual.rundir import RunDir
from bimanual.scenario.overrides import packaged_or_path, scenario_file

#: The sweep's summary, written last.
SWEEP_JSON = "sweep.json"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` command."""
    parser = subparsers.add_parser(
        "sweep",
        help="sweep scenario keys over operators: a Parquet dataset and a figure",
        description="Run every point of a sweep file over its operators on a Dask cluster "
        "(local by default) and write one row per run to a Parquet dataset.",
    )
    parser.add_argument(
        "spec",
        type=packaged_or_path("sweeps"),
        help="sweep file (TOML), e.g. configs/sweeps/pd-ff-gains.toml, or a packaged one's "
        "name (pd-ff-gains)",
    )
    parser.add_argument(
        "--scenario", type=scenario_file, help="base scenario (default: the sweep file's)"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/sweep"), help="output folder")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the sweep already in --out, if any"
    )
    parser.add_argument("--plot", metavar="METRIC", help="the figure's metric (default: [plot])")
    add_backend_arguments(parser, "every run")
    cluster.add_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check the file and --out, run the sweep with a progress bar, write the dataset, the
    figure, and ``sweep.json`` last (:class:`~bimanual.rundir.RunDir`)."""
    from tqdm import tqdm

    from bimanual.experiments import sweep as sw

    cluster.check_arguments(args)
    work = sw.load_sweep(args.spec, args.scenario, engine_of(args))
    if args.plot:
        sw.check_metric(args.plot, "--plot")
    run_dir = RunDir.open(args.out, args.overwrite)  # checked before any run
    with cluster.dask_client(args.workers, args.scheduler, args.connect_timeout) as client:
        print(cluster.describe(client))
        n = cluster.n_workers(client)
        batch = args.batch or cluster.batch_size(work.n_runs, n)
        print(f"workers warm (kernels loaded) in {sw.warm_workers(work, client):.1f} s")
        with tqdm(total=work.n_runs, desc="sweep", unit="run") as bar:
            results, timing = sw.run_sweep(work, client, batch, bar.update)
    # The dataset is written under a temporary name and renamed into place, then the
    # figure; sweep.json (the sweep's summary, with the run's id) comes last.
    root = run_dir.write_dir("runs", lambda tmp: _write_dataset(results, tmp))
    content = sw.summary(work, results, timing)
    figure = _figure(work, results, args.out, args.plot, content)
    content["timing"]["workers"] = n
    stamped = {"run_id": run_dir.run_id, **content}
    run_dir.write_text(SWEEP_JSON, json.dumps(stamped, indent=2, default=str) + "\n")
    outcomes = ", ".join(f"{k} {n}" for k, n in sorted(content["outcomes"].items()))
    print(
        f"{work.backend}: {results.num_rows} runs in {timing['wall_s']:.1f} s ({outcomes}); "
        f"batches of {batch}"
    )
    print(f"wrote {root} (Parquet, by operator) and {args.out / 'sweep.json'}")
    if figure is not None:
        print(f"wrote {figure}")
    return 0


def _figure(work: Any, results: Any, out: Path, metric: str | None, content: dict) -> Any:
    """The sweep's figure, or None; an analysis that cannot run is said (on screen and in
    ``sweep.json``'s ``figure_error``), never the end of a sweep whose results are written."""
    from bimanual.experiments import sweep as sw

    try:
        return sw.plot(work, results, out, metric)
    except Exception as exc:  # the runs are done and written: they must not be lost to a plot
        reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        print(f"sweep: no figure ({reason}); the results and {SWEEP_JSON} are written")
        content["figure_error"] = reason
        return None


def _write_dataset(results: Any, folder: Path) -> None:
    """The sweep's dataset as folder ``folder`` (``write_dataset`` writes ``<out>/runs``)."""
    from bimanual.experiments import sweep as sw

    staging = folder.with_name(folder.name + ".staging")
    os.replace(sw.write_dataset(results, staging), folder)
    staging.rmdir()
