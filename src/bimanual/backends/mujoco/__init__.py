"""A physics-engine backend: the official iCub in MuJoCo, with a real ball between the hands.

The analytic backend (:mod:`bimanual.sim`) models the ball as a massless 1-D spring-damper
along the hands' line and the arms by the iDyn tables. This package runs the same scenario,
the same operators, and the same compiled leader IK and follower controllers (the analytic
tick's code, :func:`bimanual.tick.step.controller_step`), on MuJoCo instead: the official URDF's
arms driven by joint torque, palm plates as contact geometry, a ball with mass, friction and
a soft contact of the scenario's stiffness and damping, gravity on it. It returns the same
:class:`~bimanual.sim.results.Results` (:class:`EngineResults`), so both backends' runs set
side by side (:mod:`bimanual.experiments.crosscheck`).

MuJoCo is an optional extra (``pip install -e '.[mujoco]'``): importing this package does not
import it; the first function that needs it does, through :mod:`bimanual.backends.mujoco.library`,
which says in one line what to install if it is missing.

Modules:

- :mod:`~bimanual.backends.mujoco.settings`: the ``[mujoco]`` tables of an engine file;
- :mod:`~bimanual.backends.mujoco.arm_urdf`: the official URDF made ready for MuJoCo;
- :mod:`~bimanual.backends.mujoco.world`: the compiled MuJoCo world (arms, palm plates, ball);
- :mod:`~bimanual.backends.mujoco.contact`: solref from stiffness and damping, contact readings;
- :mod:`~bimanual.backends.mujoco.controllers`: the analytic tick's controller code on the
  engine's measured state, and the leader's joint servo;
- :mod:`~bimanual.backends.mujoco.closed_loop`: the closed loop, tick by tick, and its run;
- :mod:`~bimanual.backends.mujoco.compiled_loop`: that loop compiled around libmujoco's step
  (what :func:`simulate_engine` runs);
- :mod:`~bimanual.backends.mujoco.session`: that loop stepped a few ticks at a time, the
  leader's targets given per call (the Gymnasium environment's plant);
- :mod:`~bimanual.backends.mujoco.live`: the live teleoperation's backend on it;
- :mod:`~bimanual.backends.mujoco.native`: libmujoco's functions and mjData's header and
  contacts as compiled code reads them;
- :mod:`~bimanual.backends.mujoco.python_loop`: the loop stepped in Python, the compiled
  one's reference;
- :mod:`~bimanual.backends.mujoco.results`: the run's results, the analytic backend's and more;
- :mod:`~bimanual.backends.mujoco.dynamics_check`: M, C dq, G and FK against the project's model;
- :mod:`~bimanual.backends.mujoco.squeeze`: the ball's force against its compression.
"""

from __future__ import annotations

from bimanual.backends.mujoco.closed_loop import simulate_engine
from bimanual.backends.mujoco.library import INSTALL_HINT
from bimanual.backends.mujoco.results import EngineResults
from bimanual.backends.mujoco.settings import DEFAULT_ENGINE, MujocoTable, load_engine_config

__all__ = [
    "DEFAULT_ENGINE",
    "INSTALL_HINT",
    "EngineResults",
    "MujocoTable",
    "load_engine_config",
    "simulate_engine",
]
