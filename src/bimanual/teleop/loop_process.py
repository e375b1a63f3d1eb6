"""The paced loop in a process of its own, where nothing in the server's Python can preempt it.

In one process the loop thread and the server thread share the GIL: whatever the server does
in Python (a JSON state for the page, a percentile over a million samples, a WebSocket frame)
delays the tick by as long, which measured as a lateness p99 of 2.5-3 ms (``benchmarks/
teleop_realtime.py``). Here the :class:`~bimanual.teleop.session.TeleopSession` and its
:class:`~bimanual.teleop.pacing.PacedLoop` run in a child forked from the server's process at
:meth:`LoopProcess.fork`, before any server thread exists; the child's only thread is the loop.

The two processes exchange (:mod:`bimanual.teleop.shared_state`):

- the network device's datagrams straight into the loop process: it listens on the UDP port
  itself and takes what is waiting at every tick, so a command is applied within a period of
  its arrival whatever the server is doing;
- the other devices' commands (browser, gamepad) through a shared slot the loop reads at every
  tick (no system call);
- the published state through a shared mailbox the server reads (page stream, force replies);
- lateness and latency samples through shared rings the server summarises;
- control actions (start, reset, record...) over a pipe the loop polls between ticks; their
  results come back over it and resolve the caller's future.

:class:`LoopProcess` is both halves: in the server's process it stands in for the session
(:class:`~bimanual.teleop.session.SessionPort`) and for the loop (``run``, ``stats``,
``lateness``), so the app, the server and the devices use it unchanged. Optionally the child
pins itself to a CPU and takes a real-time priority (:class:`RealtimeOptions`).
"""

from __future__ import annotations

import contextlib
import gc
import itertools
import multiprocessing
import os
import signal
import socket
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from bimanual.errors import InputError
from bimanual.interrupts import die_with_parent
from bimanual.teleop.auth import SequenceWindow
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.network import handle_device_datagram
from bimanual.teleop.pacing import PacedLoop, SampleBuffer, pacing_stats
from bimanual.teleop.safety import DropCounter
from bimanual.teleop.session import ACTIONS, TeleopSession, is_late, latency_summary
from bimanual.teleop.shared_state import SharedState

READY_TIMEOUT_S = 30.0
"""How long the server waits for the loop process to report ready [s]."""

MAX_DATAGRAM_BYTES = 2048
"""Receive buffer per datagram [bytes]; longer ones are cut and then refused as malformed."""

AUTO_PRIORITY = 50
"""``SCHED_FIFO`` priority taken by default where the OS allows it, falling back to the normal
scheduler where it does not: what ros2_control's controller manager does for its main loop
(docs.ros.org, controller_manager "Determinism"), on any kernel."""


@dataclass(frozen=True)
class RealtimeOptions:
    """How the loop's process is scheduled (both optional; Linux).

    Attributes
    ----------
    priority : int or None
        ``SCHED_FIFO`` priority 1-99 of the loop process: no normal process (the browser, the
        server) runs before it on its CPU. Needs root or ``CAP_SYS_NICE`` (or an ``rtprio``
        limit); refused, the session does not start. 0: the normal scheduler. None (the
        default): :data:`AUTO_PRIORITY` where the OS allows it, else the normal scheduler.
    cpu : int or None
        Pin the loop process to this CPU (``sched_setaffinity``).
    """

    priority: int | None = None
    cpu: int | None = None

    def __post_init__(self) -> None:
        if self.priority is not None and not 0 <= self.priority <= 99:
            raise InputError(f"real-time priority must be in 0..99, got {self.priority}")
        if self.cpu is not None and self.cpu not in os.sched_getaffinity(0):
            cpus = sorted(os.sched_getaffinity(0))
            raise InputError(f"cpu {self.cpu} is not one this process may use: {cpus}")


class _SessionDrops(DropCounter):
    """The drops counted in this process (the server's messages) plus those the loop process
    counted (the network device's datagrams) and published."""

    def __init__(self, shared: SharedState) -> None:
        super().__init__()
        self._shared = shared

    def own(self) -> dict[str, int]:
        """The counts of this process only."""
        return super().as_dict()

    def as_dict(self) -> dict[str, int]:
        """All drops, both processes'."""
        return self.plus(self._shared.state().get("drops", {}))


class LoopProcess:
    """A :class:`TeleopSession` and its paced loop in a forked child, seen from the parent.

    Parameters
    ----------
    session : TeleopSession
        The session, built in the parent; after :meth:`fork` only the child's copy runs.
    period_s : float
        Control period [s].
    spin_s : float
        Spin time before each deadline [s] (:class:`~bimanual.teleop.pacing.PacedLoop`).
    options : RealtimeOptions
        CPU pinning and priority of the child.
    """

    def __init__(
        self,
        session: TeleopSession,
        period_s: float,
        spin_s: float = 0.0,
        options: RealtimeOptions | None = None,
    ) -> None:
        self._session = session
        self.safety = session.safety
        self._shared = SharedState()
        self.drops: DropCounter = _SessionDrops(self._shared)
        self.page_stats: dict[str, Any] = {}
        self._period_s = period_s
        self._spin_s = spin_s
        self._options = options or RealtimeOptions()
        self._initial = session.state()
        self._send_lock = threading.Lock()
        self._slot_lock = threading.Lock()
        self._last_seq: int | None = None
        self._ids = itertools.count()
        self._pending: dict[int, Future[Any]] = {}
        self._ready = threading.Event()
        self._ended = threading.Event()
        self._failure: str | None = None
        self._closing = False
        self.schedule = "not started"
        """How the loop process is scheduled (``SCHED_FIFO 50``, ``normal scheduler``...)."""
        self._conn: Connection | None = None
        self._process: multiprocessing.process.BaseProcess | None = None

    # --- lifecycle (parent) -----------------------------------------------------------------

    def fork(self) -> None:
        """Start the loop process (waiting, not ticking) and the parent's reply reader.

        Call it before starting any other thread: a fork copies only the calling thread, and
        a lock another thread held at that moment would stay locked in the child.
        """
        parent, child = multiprocessing.get_context("fork").Pipe()
        self._conn = parent
        ctx = multiprocessing.get_context("fork")
        self._process = ctx.Process(target=self._child_main, args=(child,), daemon=True)
        self._process.start()
        child.close()
        threading.Thread(target=self._read_replies, name="teleop-loop-replies", daemon=True).start()
        if not self._ready.wait(READY_TIMEOUT_S) or self._failure is not None:
            self.close()
            raise InputError(f"the loop process did not start: {self._failure or 'timed out'}")

    def run(self, stop: threading.Event, duration_s: float | None = None) -> None:
        """Tick for ``duration_s`` [s] (or until ``stop``): what :meth:`PacedLoop.run` does,
        in the child; returns when its loop has ended, raising if it failed."""
        with contextlib.suppress(OSError):  # a child gone already: its reader says why
            self._send(("run", duration_s))
            while not stop.is_set() and not self._ended.is_set():
                stop.wait(0.05)
            if not self._ended.is_set():
                self._send(("stop",))
        self._ended.wait(10.0)
        if self._failure is not None:
            raise RuntimeError(self._failure)

    def close(self) -> None:
        """End the child (after any last request such as a save) and reap it."""
        if self._process is None:
            return
        self._closing = True
        with contextlib.suppress(OSError):  # the child may be gone already
            self._send(("exit",))
        self._process.join(timeout=10.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._process = None

    # --- the session's interface (parent) ---------------------------------------------------

    def submit(self, command: DeviceCommand) -> bool:
        """Offer a command; an older ``seq`` than the latest is dropped (``late``), as in
        :meth:`TeleopSession.submit`; an accepted one goes into the shared slot."""
        with self._slot_lock:
            if is_late(self._last_seq, command.seq):
                self.drops.add("late")
                return False
            self._last_seq = command.seq
            self._shared.put_command(command)
        return True

    def control(self, action: str, arg: Any = None) -> Future[Any]:
        """Queue a control action in the loop process; the future resolves when it is done."""
        if action not in ACTIONS:
            raise InputError(f"unknown control action {action!r}; known: {', '.join(ACTIONS)}")
        # The drops and page statistics counted here go with it: a save writes them.
        assert isinstance(self.drops, _SessionDrops)
        context = {"drops": self.drops.own(), "page_stats": dict(self.page_stats)}
        return self._call("control", action, arg, context)

    def open_device(self, host: str, port: int, token: str | None) -> None:
        """Have the loop process itself listen for the network device on UDP ``host:port``:
        each tick takes the datagrams waiting, so a command is applied at the first tick after
        it arrives, whatever this process is doing (raises OSError if it cannot bind)."""
        try:
            self._call("udp", host, port, token).result(timeout=READY_TIMEOUT_S)
        except InputError as exc:
            raise OSError(str(exc)) from None

    def _call(self, kind: str, *args: Any) -> Future[Any]:
        done: Future[Any] = Future()
        key = next(self._ids)
        self._pending[key] = done
        try:
            self._send((kind, key, *args))
        except OSError as exc:
            self._pending.pop(key, None)
            done.set_exception(InputError(f"the loop process is gone ({exc})"))
        return done

    def state(self) -> dict[str, Any]:
        """The latest state the loop published, with the drops counted here."""
        state = self._shared.state() or dict(self._initial)
        state["drops"] = self.drops.plus(state.get("drops", {}))
        return state

    @property
    def applied_seq(self) -> int:
        """Sequence number of the command the leader last applied (-1 before any)."""
        return self._shared.applied_seq

    @property
    def running(self) -> bool:
        """The session runs (as last published)."""
        return bool(self.state().get("running", False))

    @property
    def recording(self) -> bool:
        """The session records (as last published)."""
        return bool(self.state().get("recording", False))

    def save(self) -> str:
        """Save the recording (the child writes it); return the run directory."""
        return str(self.control("record_stop").result(timeout=120.0))

    def latency_stats(self, last: int | None = None) -> dict[str, Any]:
        """Latency [ms] from receipt (and from the sender's stamp) to the leader's command."""
        rings = self._shared.rings
        return latency_summary(rings["latency_recv"], rings["latency_send"], last)

    # --- the loop's interface (parent) ------------------------------------------------------

    @property
    def lateness(self) -> SampleBuffer:
        """The child's tick lateness samples [s] (shared)."""
        return self._shared.rings["lateness"]

    def stats(self, last: int | None = None) -> dict[str, float | int | None]:
        """Lateness summary [ms] and catch-up count, as :meth:`PacedLoop.stats`."""
        return pacing_stats(self.lateness, self._shared.batched_periods, last)

    @property
    def failure(self) -> str | None:
        """Why the child's loop failed, None while it has not."""
        return self._failure

    def _send(self, message: tuple[Any, ...]) -> None:
        if self._conn is None:
            raise OSError("the loop process was not started")
        with self._send_lock:
            self._conn.send(message)

    def _read_replies(self) -> None:
        assert self._conn is not None
        while True:
            try:
                kind, *rest = self._conn.recv()
            except (EOFError, OSError):
                break
            if kind == "ready":
                self.schedule = rest[0]
                self._ready.set()
            elif kind == "done":
                self._resolve(*rest)
            elif kind in ("failed", "ended"):
                self._failure = self._failure or rest[0]
                self._ended.set()
                self._ready.set()
        if not self._ended.is_set() and not self._closing:
            code = None if self._process is None else self._process.exitcode
            self._failure = f"the loop process ended unexpectedly (exit code {code})"
        self._ended.set()
        self._ready.set()
        for future in self._pending.values():  # the child died: nobody will answer
            if not future.done():
                future.set_exception(InputError("the loop process ended"))

    def _resolve(self, key: int, ok: bool, value: Any) -> None:
        future = self._pending.pop(key, None)
        if future is not None:
            future.set_result(value) if ok else future.set_exception(InputError(value))

    # --- the child --------------------------------------------------------------------------

    def _child_main(self, conn: Connection) -> None:
        die_with_parent()
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when a session ends
        gc.freeze()  # the parent's objects, copied: never scanned by this process's collector
        try:
            schedule = _schedule(self._options)
        except OSError as exc:
            conn.send(("failed", f"cannot schedule the loop process ({exc.strerror})"))
            return
        _ChildLoop(self, conn).serve(schedule)


class _ChildLoop:
    """The loop process's side: the session, its paced loop, the pipe."""

    def __init__(self, owner: LoopProcess, conn: Connection) -> None:
        self.conn = conn
        self.shared = owner._shared
        self.shared.map_pages()
        self.session = session = owner._session
        rings = self.shared.rings
        session.latency_recv = rings["latency_recv"]
        session.latency_send = rings["latency_send"]
        session.published = self.shared.publish
        self.loop = PacedLoop(owner._period_s, self.tick, spin_s=owner._spin_s)
        self.loop.lateness = rings["lateness"]
        session.timing = self.loop.stats
        self.stop = threading.Event()
        self.pending: list[tuple[int, Future[Any]]] = []
        self.exit = False
        self.device: socket.socket | None = None
        self.token: str | None = None
        self.window = SequenceWindow()

    def serve(self, schedule: str) -> None:
        """Report ready, then carry out requests; ``run`` paces the loop until it ends."""
        self.session.publish()
        self.conn.send(("ready", schedule))
        while not self.exit:
            try:
                message = self.conn.recv()
            except EOFError:
                return  # the parent is gone
            if message[0] == "run":
                self.run(message[1])
            else:
                self.handle(message)
                self.session.run_actions()  # not ticking: carry them out now
                self.answer()

    def run(self, duration_s: float | None) -> None:
        failure = None
        try:
            self.loop.run(self.stop, duration_s)
        except Exception as exc:  # reported to the parent, which ends the session with it
            failure = f"{type(exc).__name__}: {exc}"
        self.shared.batched_periods = self.loop.batched_periods
        self.conn.send(("ended", failure))

    def tick(self, n_ticks: int) -> None:
        """One paced iteration: requests, the latest command, the session's tick, replies."""
        while self.conn.poll():
            self.handle(self.conn.recv())
        if self.device is not None:
            self.datagrams()
        command = self.shared.new_command()
        if command is not None:
            self.session.submit(command)
        self.session.tick(n_ticks)
        self.shared.applied_seq = self.session.applied_seq
        self.shared.batched_periods = self.loop.batched_periods
        if self.pending:
            self.answer()

    def datagrams(self) -> None:
        """Take every waiting datagram of the network device, each answered with its force
        (:func:`~bimanual.teleop.network.handle_device_datagram`, as in the server)."""
        assert self.device is not None
        while True:
            try:
                data, addr = self.device.recvfrom(MAX_DATAGRAM_BYTES)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # e.g. an ICMP "port unreachable" from a departed client
                continue
            recv_ns = time.monotonic_ns()
            reply = handle_device_datagram(self.session, data, self.token, recv_ns, self.window)
            if reply is not None:
                with contextlib.suppress(OSError):  # a full buffer: the next reply will do
                    self.device.sendto(reply, addr)

    def listen(self, key: int, host: str, port: int, token: str | None) -> None:
        done: Future[Any] = Future()
        try:
            family = socket.AF_INET6 if ":" in host else socket.AF_INET
            device = socket.socket(family, socket.SOCK_DGRAM)
            device.bind((host, port))
            device.setblocking(False)
        except OSError as exc:
            done.set_exception(InputError(f"cannot listen on UDP {host}:{port}: {exc.strerror}"))
        else:
            self.device, self.token = device, token
            done.set_result(port)
        self.pending.append((key, done))

    def handle(self, message: tuple[Any, ...]) -> None:
        kind = message[0]
        if kind == "control":
            key, action, arg, context = message[1:]
            self.session.remote_drops = context["drops"]
            self.session.page_stats = context["page_stats"]
            self.pending.append((key, self.session.control(action, arg)))
        elif kind == "udp":
            self.listen(*message[1:])
        elif kind == "stop":
            self.stop.set()
        elif kind == "exit":
            self.stop.set()
            self.exit = True

    def answer(self) -> None:
        still = []
        for key, future in self.pending:
            if not future.done():
                still.append((key, future))
            elif future.exception() is not None:
                self.conn.send(("done", key, False, str(future.exception())))
            else:
                self.conn.send(("done", key, True, future.result()))
        self.pending = still


def _schedule(options: RealtimeOptions) -> str:
    """Pin and prioritise the calling process as ``options`` say; return how it is scheduled.

    Raises OSError if a pinning or an explicit priority is refused.
    """
    where = ""
    if options.cpu is not None:
        os.sched_setaffinity(0, {options.cpu})
        where = f", on cpu {options.cpu}"
    priority = AUTO_PRIORITY if options.priority is None else options.priority
    if priority == 0:
        return f"normal scheduler{where}"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        if options.priority is not None:
            raise
        return f"normal scheduler{where} (SCHED_FIFO refused: {exc.strerror})"
    return f"SCHED_FIFO {priority}{where}"
