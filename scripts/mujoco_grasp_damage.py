"""Why grasp-impedance damages the ball on MuJoCo's realistic follower: the squeeze it reaches.

Runs ``configs/icub-realistic.toml`` with ``grasp-impedance`` on MuJoCo on the paper's
operator, once as the file has it and once with each of the controller-side effects that
touch the force loop switched off (the F/T sensing, the 200 Hz / 8 ms timing, the torque
loop), and prints for each: the outcome and its time, the engine's squeeze (the two palms'
penetrations summed) and follower normal force at the end against the ball's damage limit,
and the controller's set point and its F/T reading. ::

    python scripts/mujoco_grasp_damage.py [--duration 20]
"""

from __future__ import annotations

import argparse

import numpy as np

from bimanual.backends.mujoco import load_engine_config, simulate_engine
from bimanual.scenario.loading import load_scenario

CASES = {
    "as the file has it": {},
    "no F/T sensing": {"follower.sensing.enabled": False},
    "no 200 Hz / 8 ms timing": {"follower.timing.enabled": False},
    "no torque loop": {"follower.torque_loop.enabled": False},
    "rotors in the controller's model": {"follower.motors.in_model": True},
    "no squeeze integral": {"controller.grasp.force_integral_gain_per_s": 0.0},
    "ideal controller side": {
        "follower.sensing.enabled": False,
        "follower.timing.enabled": False,
        "follower.torque_loop.enabled": False,
    },
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="[s] each run")
    parser.add_argument("--controller", default="grasp-impedance")
    args = parser.parse_args()
    base = load_scenario("configs/icub-realistic.toml").with_overrides(
        {
            "controller.name": args.controller,
            "time.duration_s": args.duration,
            "operator.duration_s": args.duration,
        }
    )
    engine = load_engine_config()
    limit = base.ball.damage_compression
    print(f"damage at squeeze > {1e3 * limit:.1f} mm; set point "
          f"{base.config.controller.grasp.squeeze_force_n} N")  # fmt: skip
    for label, overrides in CASES.items():
        res = simulate_engine(base.with_overrides(overrides), engine)
        squeeze = res.engine_signal("squeeze")
        normal = res.engine_signal("normal_force_f")
        t = res["t"]
        k = int(np.argmax(squeeze))
        fn_meas = np.linalg.norm(res["force_meas"], axis=1)
        print(
            f"{label}: {res.outcome} at {t[-1]:.3f} s; squeeze max {1e3 * squeeze[k]:.2f} mm "
            f"at {t[k]:.3f} s, follower normal force there {normal[k]:.2f} N "
            f"(median over the run {np.median(normal):.2f} N); F/T reading there "
            f"{fn_meas[max(k - 1, 0)]:.2f} N; squeeze at 1 s "
            f"{1e3 * squeeze[min(len(t) - 1, int(1.0 / base.dt))]:.2f} mm"
        )


if __name__ == "__main__":
    main()
