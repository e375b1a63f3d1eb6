"""A run streamed to disk as it is computed: its memory does not grow with its duration.

:func:`simulate_streamed` is ``bimanual simulate``'s run. Chunk after chunk of the compiled
loop (:data:`bimanual.sim.run.CHUNK_S` of simulated time each), the new rows go to

- the parquet writer (:class:`bimanual.sim.results.RecordingWriter`): every ``record_every``-th
  tick and the last one, in row groups, into the run directory's temporary file, renamed into
  place when the run ends (:class:`bimanual.rundir.RunDir`);
- :class:`bimanual.metrics.running.RunningMetrics`: every tick, so the summary's metrics
  do not depend on the decimation.

The operator's targets are drawn chunk by chunk too (:class:`bimanual.sim.run.TargetStream`).
The summary is written last, by :meth:`StreamedRun.save_summary`.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from bimanual._jit import release_freed_memory
from bimanual.errors import InputError
from bimanual.metrics.running import RunningMetrics
from bimanual.operator import Source
from bimanual.operator.reactive import ReactiveHuman
from bimanual.rundir import SUMMARY, RunDir
from bimanual.scenario.loading import Scenario
from bimanual.sim.reactive import effort_event, reactive_stepper
from bimanual.sim.results import RecordingWriter, Results, nest_metrics, summary_fields
from bimanual.sim.run import (
    TargetStream,
    check_run_size,
    chunk_ticks,
    end_events,
    operator_period,
    run_in_chunks,
    tick_inputs,
)
from bimanual.tick.loop import make_loop
from bimanual.tick.step import N_COLUMNS, RUNNING, record_start, run_ticks

#: The recording's file in a run directory.
TIMESERIES = "timeseries.parquet"


@dataclass
class StreamedRun:
    """A run whose recording was streamed to ``timeseries.parquet``.

    Attributes
    ----------
    scenario : Scenario
        What was run.
    outcome : str
        One of :data:`bimanual.sim.results.OUTCOMES`.
    events : list of dict
        Timed events.
    wall_time_s : float
        Wall time of the loop (compilation excluded; writing the recording included).
    ticks : int
        Ticks run.
    duration_s : float
        Simulated time run [s].
    record_every : int
        Every how many ticks a row was written (plus the last tick).
    recorded_rows : int
        Rows in the parquet.
    metrics : RunningMetrics
        The metrics over every tick.
    """

    scenario: Scenario
    outcome: str
    events: list[dict[str, Any]]
    wall_time_s: float
    ticks: int
    duration_s: float
    record_every: int
    recorded_rows: int
    metrics: RunningMetrics = field(repr=False)

    def summary(self) -> dict[str, Any]:
        """Everything ``summary.json`` holds: :meth:`Results.summary`'s keys, and the
        decimation (``record_every``, ``recorded_rows``)."""
        metrics = {
            **nest_metrics(self.metrics.paper()),
            "metrics": nest_metrics({f"m.{k}": v for k, v in self.metrics.flat().items()})["m"],
        }
        fields = summary_fields(
            self.scenario, self.outcome, self.duration_s, metrics, self.events,
            self.wall_time_s, self.ticks,
        )  # fmt: skip
        return {**fields, "record_every": self.record_every, "recorded_rows": self.recorded_rows}

    def save_summary(self, run: RunDir) -> dict[str, Any]:
        """Write ``summary.json`` (last, after the recording and any figure); return it."""
        summary = {"run_id": run.run_id, **self.summary()}
        run.write_text(SUMMARY, json.dumps(summary, indent=2) + "\n")
        return summary


def check_record_every(n: int) -> int:
    """``n`` if it is a decimation factor (an integer >= 1); else a one-line InputError."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"--record-every {n!r}: must be an integer >= 1 (every N-th tick)")
    return n


def disk_need(scenario: Scenario, record_every: int = 1) -> float:
    """Disk for the recording: its raw size, a bound of the compressed parquet [bytes]."""
    rows = scenario.n_ticks // record_every + 2
    return rows * N_COLUMNS * 8.0


def simulate_streamed(
    scenario: Scenario,
    run: RunDir,
    source: Source | None = None,
    stop: Callable[[], bool] | None = None,
    record_every: int = 1,
) -> StreamedRun:
    """Run ``scenario`` and stream its recording into ``run``'s ``timeseries.parquet``.

    The run ends as :func:`bimanual.sim.run.simulate` ends (``interrupted`` when ``stop()``
    returned true between chunks); the parquet is complete (its footer written) and renamed
    into place whatever the outcome. The summary is not written (:meth:`StreamedRun.save_summary`).

    Raises
    ------
    InputError
        If ``record_every`` is not an integer >= 1, or the run's memory (one chunk) exceeds
        the limit.
    """
    check_record_every(record_every)
    check_run_size(scenario, streamed=True, record_every=record_every)
    source = scenario.operator if source is None else source
    box: list[StreamedRun] = []
    run.write(
        TIMESERIES,
        lambda path: box.append(_stream(scenario, source, stop, record_every, path, run)),
    )
    return box[0]


def _stream(
    scenario: Scenario,
    source: Source,
    stop: Callable[[], bool] | None,
    every: int,
    path: Path,
    run: RunDir,
) -> StreamedRun:
    """The run, its rows written to ``path`` as they come."""
    n, chunk = scenario.n_ticks, chunk_ticks(scenario)
    targets = TargetStream(scenario, source)
    prep = tick_inputs(scenario)
    loop = make_loop(prep.params, prep.law, prep.state)
    buf = np.zeros((chunk + 1, N_COLUMNS))
    # A reactive operator's targets depend on the run: its stepper makes them tick by tick.
    stepper = reactive_stepper(scenario, source) if isinstance(source, ReactiveHuman) else None
    first = targets.rows(min(chunk, n)) if stepper is None else stepper.first_target()[None]
    record_start(loop, first[0], buf)
    if stepper is None:
        run_ticks(loop, first, buf, 0)  # compile (or load from the cache) outside the timing
    else:
        stepper(loop, buf, 0)
    release_freed_memory()  # what loading the kernels parsed, before the run's buffers
    metrics = RunningMetrics(scenario.dt, operator_period(source))
    pending = [first] if stepper is None else []
    with RecordingWriter(path, run.run_id) as writer:
        metrics.add(buf[:1])
        writer.add(buf[:1])

        def step(done: int, m: int) -> int:
            if stepper is not None:
                ran = stepper(loop, buf, m)
            else:
                tg = pending.pop() if pending else targets.rows(m)
                ran = int(run_ticks(loop, tg[: m + 1], buf, m))
            block = buf[1 : ran + 1]
            metrics.add(block)
            ticks = done + 1 + np.arange(ran)
            writer.add(block[ticks % every == 0])
            buf[0] = buf[ran]  # the last row, kept in case it ends the run undecimated
            return ran

        start = time.perf_counter()
        status = prep.state.status
        done, interrupted = run_in_chunks(n, chunk, step, stop, lambda: bool(status[0] == RUNNING))
        if done % every != 0:
            writer.add(buf[:1])  # the final tick, always recorded
        wall = time.perf_counter() - start
        outcome, events = end_events(
            scenario, buf[0], int(status[0]), interrupted, targets.n_clipped
        )
        if stepper is not None:
            events.append(effort_event(stepper, scenario.dt))
        writer.finish(outcome)
    return StreamedRun(
        scenario, outcome, events, wall, done, float(buf[0, 0]), every, writer.rows, metrics
    )


def read_results(path: Path, scenario: Scenario, outcome: str, max_rows: int = 20_000) -> Results:
    """A recording read back from ``path`` for a figure: at most ~``max_rows`` rows, evenly
    strided, the last always in (so a long run's figure never holds the whole run)."""
    file = pq.ParquetFile(path)
    total = file.metadata.num_rows
    stride = max(1, math.ceil(total / max_rows))
    picked: list[np.ndarray] = []
    seen = 0
    for batch in file.iter_batches(batch_size=10 * stride if stride > 1 else 10_000):
        block = np.column_stack([c.to_numpy(zero_copy_only=False) for c in batch.columns])
        index = seen + np.arange(len(block))
        keep = (index % stride == 0) | (index == total - 1)
        picked.append(block[keep])
        seen += len(block)
    data = np.concatenate(picked) if picked else np.zeros((0, N_COLUMNS))
    return Results(scenario, data, outcome)
