"""A running teleoperation: the paced loop (in a process of its own, or a thread), the server's
asyncio thread, the device.

:class:`TeleopApp` wires a :class:`~bimanual.teleop.session.TeleopSession` to its inputs and
viewers and runs them; the CLI (``bimanual teleop``) and the end-to-end tests both use it.
"""

from __future__ import annotations

import asyncio
import secrets
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from aiohttp import web

from bimanual.errors import InputError
from bimanual.teleop.auth import check_key
from bimanual.teleop.backend import LiveBackend
from bimanual.teleop.channel import ChannelSettings, LiveChannel
from bimanual.teleop.loop_process import LoopProcess, RealtimeOptions
from bimanual.teleop.network import DeviceDatagramProtocol
from bimanual.teleop.pacing import PacedLoop
from bimanual.teleop.page import PageScene, is_loopback, open_scene
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.server import ServerConfig, build_app
from bimanual.teleop.session import SessionPort, TeleopSession

DEVICES = ("browser", "gamepad", "network")
LOOPS = ("process", "thread")
"""Where the paced loop runs: a process of its own (:mod:`bimanual.teleop.loop_process`), or
a thread beside the server's, sharing its GIL (the first design, kept for comparison)."""
DEFAULT_LOOP = "process" if sys.platform.startswith("linux") else "thread"
"""A forked loop process needs Linux (fork is unsafe on macOS, absent on Windows)."""


def control_token(host: str, token: str | None, no_token: bool = False) -> str | None:
    """The token the page's control requires: the given one, else a random one; none only
    on loopback when asked for (``no_token``, ``--no-token``).

    On loopback too: a page the operator opens elsewhere can open a WebSocket to
    ``127.0.0.1``, and without a token it used to get control. A given token shorter than
    :data:`~bimanual.teleop.auth.MIN_KEY_CHARS` (an empty one included, which silently
    removed all protection) is refused.
    """
    if no_token and not is_loopback(host):
        raise InputError(f"--no-token: only on loopback, not with --host {host}")
    if no_token and token is not None:
        raise InputError("give --no-token or a token, not both")
    if token is not None:
        return check_key(token)
    return None if no_token else secrets.token_urlsafe(16)


def device_key(host: str, given: str | None, token: str | None) -> str | None:
    """The key the network device signs its datagrams with: the control token when one was
    given or when bound beyond loopback; on loopback with a generated token, none (a web
    page cannot send UDP, and a local driver need not be told a key that changes every
    start)."""
    return token if given is not None or not is_loopback(host) else None


def check_origin(origin: str) -> str:
    """An ``--allow-origin`` value: ``scheme://host[:port]``, as a browser sends ``Origin``."""
    parsed = urlsplit(origin)
    if (
        parsed.scheme not in ("http", "https")
        or not parsed.hostname
        or parsed.path
        or parsed.query
        or parsed.fragment
        or parsed.username is not None
    ):
        raise InputError(
            f"--allow-origin {origin!r}: give an origin as scheme://host[:port], "
            "e.g. http://192.168.1.20:8765"
        )
    return origin.rstrip("/")


@dataclass
class AppConfig:
    """How to run a live session.

    Attributes
    ----------
    device : str
        ``browser``, ``gamepad`` or ``network``.
    host : str
        Interface to bind (default loopback).
    port : int
        TCP port of the page and WebSocket; the network device listens on the same UDP port.
        0 picks a free one.
    stream_hz : float
        State messages per second to each page [Hz].
    spin_s : float
        Spin time [s] before each tick's deadline (see :mod:`bimanual.teleop.pacing`).
    token : str or None
        Control token; generated when not given (unless ``no_token``).
    no_token : bool
        On loopback only: give control to any client, without a token (``--no-token``).
    allowed_origins : tuple of str
        Origins besides the page's own whose pages may open the WebSocket
        (``--allow-origin``).
    out_dir : Path or None
        Where recordings go.
    switch_interval_s : float
        CPython's GIL switch interval [s] while the app runs. The default 5 ms would let the
        server thread delay a 1 ms tick by up to 5 ms; 0.2 ms bounds that wait.
    meshes : bool
        Draw the iCub's meshes (converted once into the cache); False: stick figures.
    loop : str
        ``process`` (the loop in its own process) or ``thread`` (see :data:`LOOPS`).
    realtime : RealtimeOptions
        CPU pinning and real-time priority of the loop process (``loop="process"`` only).
    channel : ChannelSettings or None
        A delayed, jittered, lossy channel between device and simulation, both ways
        (``--channel``, :mod:`bimanual.teleop.channel`); None: none.
    """

    device: str = "browser"
    host: str = "127.0.0.1"
    port: int = 8765
    stream_hz: float = 60.0
    spin_s: float = 0.0
    token: str | None = None
    no_token: bool = False
    allowed_origins: tuple[str, ...] = ()
    out_dir: Path | None = None
    switch_interval_s: float = 2e-4
    meshes: bool = True
    loop: str = DEFAULT_LOOP
    realtime: RealtimeOptions = field(default_factory=RealtimeOptions)
    channel: ChannelSettings | None = None


class TeleopApp:
    """Run a backend live: ``start()``, then ``wait()`` or ``stop()``."""

    def __init__(
        self, backend: LiveBackend, config: AppConfig, safety: SafetyConfig | None = None
    ) -> None:
        if config.device not in DEVICES:
            raise InputError(f"unknown device {config.device!r}; known: {', '.join(DEVICES)}")
        if config.loop not in LOOPS:
            raise InputError(f"unknown loop {config.loop!r}; known: {', '.join(LOOPS)}")
        if not 1.0 <= config.stream_hz <= 1000.0:
            raise InputError(f"stream rate must be in 1..1000 Hz, got {config.stream_hz}")
        self.config = config
        self.token = control_token(config.host, config.token, config.no_token)
        self.device_key = device_key(config.host, config.token, self.token)
        self.allowed_origins = tuple(check_origin(o) for o in config.allowed_origins)
        # The network device gets a fresh force every period; a page needs one per frame.
        publish_every = 1 if config.device == "network" else round(1 / (backend.dt * 240))
        channel = None if config.channel is None else LiveChannel(config.channel, backend.dt)
        session = TeleopSession(
            backend, safety or SafetyConfig(), publish_every=publish_every,
            out_dir=config.out_dir, channel=channel,
        )  # fmt: skip
        self.session: SessionPort
        self.loop: PacedLoop | LoopProcess
        if config.loop == "process":
            process = LoopProcess(session, backend.dt, config.spin_s, config.realtime)
            self.session, self.loop = process, process
        else:
            self.session, self.loop = session, PacedLoop(backend.dt, session.tick, config.spin_s)
            session.timing = self.loop.stats
        # Before any thread starts: a first conversion of the meshes takes a few seconds.
        self.scene: PageScene = open_scene(config.meshes)
        self.port = config.port
        self.extra_threads: list[threading.Thread] = []
        self._stop = threading.Event()
        self._failure: Exception | None = None
        self._started = threading.Event()
        self._error: BaseException | None = None
        self._aio: asyncio.AbstractEventLoop | None = None
        self._server_thread = threading.Thread(target=self._serve, name="teleop-server")
        self._loop_thread = threading.Thread(target=self._pace, name="teleop-loop")
        self._duration: float | None = None

    @property
    def url(self) -> str:
        """The page's address (with the token, when one is required)."""
        host = f"[{self.config.host}]" if ":" in self.config.host else self.config.host
        query = f"?token={self.token}" if self.token else ""
        return f"http://{host}:{self.port}/{query}"

    def start(self, duration_s: float | None = None) -> None:
        """Start the server and the paced loop (which ends after ``duration_s`` if given)."""
        self._duration = duration_s
        if isinstance(self.loop, LoopProcess):
            self.loop.fork()  # before any thread of ours exists (see LoopProcess.fork)
        self._switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(self.config.switch_interval_s)
        self._server_thread.start()
        self._started.wait(timeout=10.0)
        if self._error is not None:
            raise InputError(f"cannot serve on {self.config.host}:{self.port}: {self._error}")
        self._loop_thread.start()
        for thread in self.extra_threads:
            thread.start()

    def wait(self, until: Callable[[], bool] | None = None) -> None:
        """Block until the loop ends (duration reached, :meth:`stop`, a failure) or until
        ``until()`` (polled every 0.2 s) is true."""
        while self._loop_thread.is_alive() and not (until is not None and until()):
            self._loop_thread.join(timeout=0.2)

    @property
    def failure(self) -> str | None:
        """Why the loop died (``"ValueError: ..."``), None while it has not failed."""
        exc = self._failure
        return None if exc is None else f"{type(exc).__name__}: {exc}"

    def stop_loop(self) -> None:
        """Stop the paced loop; the session still answers (a save, the last state)."""
        self._stop.set()
        if self._loop_thread.is_alive():
            self._loop_thread.join()

    def stop(self) -> None:
        """Stop the loop, the devices and the server, and end the loop's process."""
        self.stop_loop()
        for thread in self.extra_threads:
            thread.join(timeout=2.0)
        if self._aio is not None and self._server_thread.is_alive():
            self._aio.call_soon_threadsafe(self._aio.stop)
            self._server_thread.join(timeout=5.0)
        if hasattr(self, "_switch_interval"):
            sys.setswitchinterval(self._switch_interval)
        if isinstance(self.loop, LoopProcess):
            self.loop.close()

    @property
    def stopping(self) -> threading.Event:
        """Set when the app stops; device threads poll it."""
        return self._stop

    @property
    def loop_schedule(self) -> str:
        """Where the loop runs and how it is scheduled."""
        if isinstance(self.loop, LoopProcess):
            return f"its own process, {self.loop.schedule}"
        return "a thread beside the server's (shares its GIL)"

    def stats(self) -> dict[str, Any]:
        """Pacing, latency and drop figures of the session so far."""
        return {
            "loop": self.loop_schedule,
            "pacing": self.loop.stats(),
            "latency": self.session.latency_stats(),
            "drops": self.session.drops.as_dict(),
            "page": self.session.page_stats,
        }

    def _pace(self) -> None:
        # A failure ends the session (the server and devices stop too) and is kept for the
        # command to report, instead of a thread dying while the command exits 0.
        try:
            self.loop.run(self._stop, self._duration)
        except Exception as exc:
            self._failure = exc
            self._stop.set()

    def _serve(self) -> None:
        aio = asyncio.new_event_loop()
        self._aio = aio
        try:
            runner = aio.run_until_complete(self._open(aio))
        except OSError as exc:
            self._error = exc
            self._started.set()
            aio.close()
            return
        self._started.set()
        try:
            aio.run_forever()
        finally:
            aio.run_until_complete(runner.cleanup())
            aio.close()

    async def _open(self, aio: asyncio.AbstractEventLoop) -> web.AppRunner:
        server = ServerConfig(
            device=self.config.device,
            token=self.token,
            stream_hz=self.config.stream_hz,
            timing=self.loop.stats,
            scene=self.scene,
            allowed_origins=self.allowed_origins,
        )
        runner = web.AppRunner(build_app(self.session, server), access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, self.config.host, self.config.port)
        await site.start()
        self.port = int(runner.addresses[0][1])
        if self.config.device == "network" and isinstance(self.loop, LoopProcess):
            self.loop.open_device(self.config.host, self.port, self.device_key)
        elif self.config.device == "network":
            await aio.create_datagram_endpoint(
                lambda: DeviceDatagramProtocol(self.session, self.device_key),
                local_addr=(self.config.host, self.port),
            )
        return runner
