"""``bimanual teleop``: drive the leader live from a browser, a gamepad or a network device."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from bimanual import arguments
from bimanual.errors import InputError
from bimanual.interrupts import Interrupts
from bimanual.scenario.overrides import add_scenario


def register(subparsers: Any) -> None:
    """Add the ``teleop`` subcommand."""
    p = subparsers.add_parser(
        "teleop",
        help="live teleoperation: the simulation paced to real time, a human on the leader",
        description="Run the scenario paced to real time; the leader follows a live device.",
    )
    add_scenario(p)
    p.add_argument(
        "--device",
        choices=("browser", "gamepad", "network"),
        default="browser",
        help="what moves the leader: the page's pad (browser, mouse or touch), an SDL gamepad "
        "(the [gamepad] extra), or a haptic bridge streaming signed UDP datagrams to --port",
    )
    p.add_argument("--controller", default=None, help="follower controller (default: scenario's)")
    arguments.add_backend_arguments(p, "the live session")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default loopback)")
    p.add_argument(
        "--port", type=arguments.port, default=8765, help="TCP page/WebSocket and UDP device port"
    )
    p.add_argument(
        "--token",
        default=None,
        help="control token and device key, >= 16 characters (generated off loopback)",
    )
    p.add_argument(
        "--token-file", type=Path, default=None, help="read the token from this file (mode 600)"
    )
    p.add_argument(
        "--no-token",
        action="store_true",
        help="loopback only: any local client (any page's script too) gets control, no token",
    )
    p.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="ORIGIN",
        help="also let pages of this origin (scheme://host[:port]) open the WebSocket",
    )
    p.add_argument("--out", type=Path, default=Path("runs/teleop"), help="recordings go here")
    p.add_argument("--record", action="store_true", help="record from the start, save at exit")
    p.add_argument(
        "--duration", type=arguments.positive, default=None, help="stop after this many seconds"
    )
    p.add_argument("--autostart", action="store_true", help="run without waiting for Start")
    # Upper bounds of the numbers below (issue 35: every number from outside range-checked):
    # a watchdog of more than 10 s guards nothing; 5 m/s is beyond any hand motion a human
    # commands (and the iCub's); 0.5 m of device box is beyond any desk device (the Falcon's
    # is +-5 cm); pages cannot be sent states faster than the 1 kHz tick makes them; a spin
    # longer than one 1 ms tick starves the loop; a dead zone near 1 leaves no travel.
    p.add_argument(
        "--timeout-ms",
        type=arguments.real(0.0, 10_000.0, strict=True),
        default=100.0,
        help="watchdog timeout [ms]",
    )
    p.add_argument(
        "--max-speed",
        type=arguments.real(0.0, 5.0, strict=True),
        default=0.5,
        help="command speed limit [m/s]",
    )
    p.add_argument(
        "--workspace",
        type=arguments.real(0.0, 0.5, strict=True),
        default=0.06,
        help="device box half-width [m]",
    )
    p.add_argument(
        "--stream-hz",
        type=arguments.real(0.0, 1000.0, strict=True),
        default=60.0,
        help="state updates to pages [Hz]",
    )
    p.add_argument(
        "--spin-us",
        type=arguments.real(0.0, 1000.0),
        default=0.0,
        help="spin before each tick [us]",
    )
    p.add_argument(
        "--gamepad-index", type=arguments.integer(0), default=0, help="which SDL joystick"
    )
    p.add_argument(
        "--gamepad-mode",
        choices=("position", "velocity"),
        default="position",
        help="full deflection is the workspace edge (position) or 0.1 m/s (velocity)",
    )
    p.add_argument(
        "--dead-zone", type=arguments.real(0.0, 0.95), default=0.08, help="gamepad dead zone [0..1)"
    )
    p.add_argument(
        "--loop",
        choices=("process", "thread"),
        default=None,
        help="where the paced loop runs (default: its own process on Linux)",
    )
    p.add_argument(
        "--rt-priority",
        type=arguments.integer(0, 99),
        default=None,
        help="SCHED_FIFO priority of the loop process (default: 50 where allowed; 0: normal)",
    )
    p.add_argument(
        "--cpu", type=arguments.integer(0), default=None, help="pin the loop process to this CPU"
    )
    p.add_argument(
        "--channel",
        action="store_true",
        help="a delayed, jittered, lossy channel between device and simulation, both ways: "
        "the scenario's [channel] (the options below change its values)",
    )
    p.add_argument(
        "--channel-delay-ms",
        type=arguments.real(0.0, 10_000.0),
        default=None,
        help="the channel's one-way delay [ms] (implies --channel)",
    )
    p.add_argument(
        "--channel-jitter-ms",
        type=arguments.real(0.0, 10_000.0),
        default=None,
        help="the channel's extra delay, uniform in [0, this] [ms] (implies --channel)",
    )
    p.add_argument(
        "--channel-loss",
        type=arguments.real(0.0, 1.0),
        default=None,
        help="the probability that a packet is lost, in [0, 1] (implies --channel)",
    )
    p.add_argument("--stats-json", type=Path, default=None, help="write timing figures here")
    p.add_argument("--no-meshes", action="store_true", help="stick figures, not the iCub's meshes")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Open the backend, serve the page, pace the loop; Ctrl-C (or --duration) ends it."""
    from bimanual.teleop.app import DEFAULT_LOOP, AppConfig, TeleopApp
    from bimanual.teleop.loop_process import RealtimeOptions
    from bimanual.teleop.safety import SafetyConfig
    from bimanual.teleop.simulation import open_backend

    if not args.scenario.is_file():
        raise InputError(f"scenario file not found: {args.scenario}")
    arguments.check_engine_option(args)
    safety = SafetyConfig(
        timeout_s=args.timeout_ms / 1e3,
        max_speed_m_s=args.max_speed,
        workspace_half_m=args.workspace,
    )
    from bimanual.teleop.auth import check_key, read_key_file

    if args.token is not None and args.token_file is not None:
        raise InputError("give --token or --token-file, not both")
    token = read_key_file(args.token_file) if args.token_file is not None else args.token
    realtime = RealtimeOptions(priority=args.rt_priority, cpu=args.cpu)
    if token is not None:
        check_key(token)  # before the backend's compile: a bad token is refused at once
    from bimanual.teleop.app import check_origin, control_token

    control_token(args.host, token, args.no_token)  # likewise: --no-token off loopback
    origins = tuple(check_origin(o) for o in args.allow_origin)
    if args.record:  # checked now, not at exit, when the session would be lost
        from bimanual.rundir import check_dir_out

        check_dir_out(args.out)
    channel = _channel(args)  # before the backend's compile: bad values refused at once
    backend = open_backend(args.scenario, args.controller, args.backend, args.engine)
    config = AppConfig(
        device=args.device,
        host=args.host,
        port=args.port,
        stream_hz=args.stream_hz,
        spin_s=args.spin_us * 1e-6,
        token=token,
        no_token=args.no_token,
        allowed_origins=origins,
        out_dir=args.out,
        meshes=not args.no_meshes,
        loop=args.loop or DEFAULT_LOOP,
        realtime=realtime,
        channel=channel,
    )
    app = TeleopApp(backend, config, safety)
    if args.device == "gamepad":
        _attach_gamepad(app, args)
    app.start(duration_s=args.duration)
    if args.autostart or args.record:
        app.session.control("record_start" if args.record else "start").result(timeout=5)
        if args.record:
            app.session.control("start").result(timeout=5)
    print(f"bimanual teleop: open {app.url}  (device: {args.device})", flush=True)
    print(f"bimanual teleop: loop: {app.loop_schedule}", flush=True)
    if app.scene.reason and not args.no_meshes:
        print(f"bimanual teleop: stick figures: {app.scene.reason}", flush=True)
    if args.token_file is not None:
        print(f"bimanual teleop: control token: the one in {args.token_file}", flush=True)
    elif app.token:
        print(f"bimanual teleop: control token: {app.token}", flush=True)
    # SIGINT, SIGTERM and SIGHUP all end the session the same way: the loop stops, and a
    # recording is saved (SIGTERM and SIGHUP used to kill it unsaved).
    with Interrupts() as interrupts:
        try:
            app.wait(until=interrupts.requested)
            app.stop_loop()  # the session still answers: the save below
            if app.session.recording:  # not after a Stop recording on the page
                print(f"bimanual teleop: {_save(app.session)}", flush=True)
            stats = app.stats()
        finally:
            app.stop()
    text = json.dumps(stats, indent=2)
    if args.stats_json is not None:
        args.stats_json.write_text(text)
    print(text, file=sys.stderr)
    if app.failure is not None:
        raise InputError(f"the simulation loop failed: {app.failure}")
    return 0


def _channel(args: argparse.Namespace) -> Any:
    """The live channel's settings: the scenario's ``[channel]`` with the options' values
    (None when neither ``--channel`` nor a ``--channel-*`` value is given)."""
    from bimanual.scenario import load_scenario
    from bimanual.teleop.channel import ChannelSettings

    given = (args.channel_delay_ms, args.channel_jitter_ms, args.channel_loss)
    if not args.channel and all(v is None for v in given):
        return None
    table = load_scenario(args.scenario).config.channel
    delay, jitter, loss, seed, buffered = (
        (0.0, 0.0, 0.0, 0, True)
        if table is None
        else (table.delay_s, table.jitter_s, table.loss_probability, table.seed,
              table.jitter_buffer)
    )  # fmt: skip
    return ChannelSettings(
        delay_s=delay if args.channel_delay_ms is None else args.channel_delay_ms / 1e3,
        jitter_s=jitter if args.channel_jitter_ms is None else args.channel_jitter_ms / 1e3,
        loss_probability=loss if args.channel_loss is None else args.channel_loss,
        seed=seed,
        jitter_buffer=buffered,
    )


def _save(session: Any) -> str:
    """Save the recording at exit: what was saved, or why nothing was (no tick ran)."""
    try:
        return f"saved {session.save()}"
    except InputError as exc:
        return f"nothing saved: {exc}"


def _attach_gamepad(app: Any, args: argparse.Namespace) -> None:
    from bimanual.teleop.gamepad import GamepadConfig, GamepadDevice

    config = GamepadConfig(
        index=args.gamepad_index,
        mode=args.gamepad_mode,
        dead_zone=args.dead_zone,
        half_m=min(args.workspace, 0.05),
    )
    device = GamepadDevice(app.session, config)
    device.open()
    app.extra_threads.append(device.thread(app.stopping))
