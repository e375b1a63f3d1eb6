"""Teleoperation: a human drives the leader live from a browser, a gamepad or a device bridge.

The server (:mod:`bimanual.teleop.server`) paces a :class:`~bimanual.sim.live.LiveSession` at
the control rate and streams the arms, the ball and the contact force to the page; the inputs
pass the safety layer (:mod:`bimanual.teleop.safety`: limits, watchdog, dropped messages).
"""
