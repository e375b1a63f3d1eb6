"""Teleoperation: a human drives the leader live from a browser, a gamepad or a device bridge.

The paced loop steps a :class:`~bimanual.teleop.session.TeleopSession` at the control rate, in
a process of its own (:mod:`bimanual.teleop.loop_process`) or a thread
(:mod:`bimanual.teleop.app`); the session drives a
:class:`~bimanual.teleop.backend.LiveBackend`, and the server (:mod:`bimanual.teleop.server`)
streams the arms, the ball and the contact force to the page. The inputs pass the safety layer
(:mod:`bimanual.teleop.safety`: limits, watchdog, dropped messages). The backend is the
compiled simulation (:class:`bimanual.sim.live.LiveSimulation`), opened by the adapter
:mod:`bimanual.teleop.simulation`, the one module here that imports :mod:`bimanual.sim`.
"""
