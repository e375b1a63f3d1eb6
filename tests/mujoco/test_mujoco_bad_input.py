"""Bad input to the commands that take ``--backend``, and an unstable engine's run.

Every refusal is one line naming the option or key, exit 2, before any work; a run the engine
cannot hold ends ``diverged`` with the rows before it kept.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from bimanual.envs import CarryBallEnv, EnvConfig
from bimanual.scenario.loading import Scenario

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "configs" / "sweeps" / "pd-ff-gains.toml"
#: Each command with its required arguments.
COMMANDS = {
    "simulate": ["simulate"],
    "tune": ["tune", "--controller", "pd-ff", "--space", "pd-ff"],
    "sweep": ["sweep", str(SWEEP)],
    "teleop": ["teleop"],
}
#: Engine files with a value the engine cannot take, and the key the error names.
BAD_ENGINES = (
    ("[mujoco.ball]\nfriction = 0.0\n", "mujoco.ball.friction: MuJoCo ball: friction must be > 0"),
    ("[mujoco.ball]\nmass_kg = -0.05\n", "mujoco.ball.mass_kg: MuJoCo ball: mass_kg must be > 0"),
    ("[ball]\nradius_m = 0.1\n", "unknown key ball; known: mujoco"),  # an analytic table
)


def _refused(done: object, message: str) -> None:
    err = done.stderr.strip()  # type: ignore[attr-defined]
    assert done.returncode == 2, err  # type: ignore[attr-defined]
    assert len(err.splitlines()) == 1 and message in err, err


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_bad_backend_or_engine_is_one_line_and_exit_2(
    command: str, tmp_path: Path, cli: Callable[..., object]
) -> None:
    base = [*COMMANDS[command], "--out", str(tmp_path / "out")]
    _refused(cli(*base, "--backend", "bullet"), "argument --backend: invalid choice: 'bullet'")
    _refused(cli(*base, "--engine", "x.toml"), "--engine: the MuJoCo backend's option")
    for text, message in BAD_ENGINES:
        engine = tmp_path / "engine.toml"
        engine.write_text(text)
        _refused(cli(*base, "--backend", "mujoco", "--engine", str(engine)), message)
    if command != "simulate":  # simulate opens its run directory first
        assert not (tmp_path / "out").exists()


def test_a_key_of_the_other_backend_is_one_line_and_exit_2(
    tmp_path: Path, cli: Callable[..., object]
) -> None:
    out = ["--out", str(tmp_path / "out")]
    # the engine's table in a scenario (the analytic backend's file)
    _refused(cli("simulate", "--set", "mujoco.ball.friction=0.3", *out), "unknown key mujoco")
    # the analytic model's implicit servo on the engine
    servo = ["--backend", "mujoco", "--set", 'follower.servo="implicit"']
    message = "follower.servo: the MuJoCo backend runs the follower as a digital servo"
    _refused(cli("simulate", *servo, *out), message)
    _refused(cli(*COMMANDS["tune"], *servo, *out), message)
    _refused(cli(*COMMANDS["simulate"], "--backend", "mujoco", "--record-every", "2", *out),
             "--record-every: the analytic backend's option")  # fmt: skip


def test_an_episode_the_engine_cannot_hold_ends_diverged_with_its_rows(paper: Scenario) -> None:
    """Kd0 x 1000 (the gain action at +1 with a gain range of 1000): the wrist's digital
    servo goes unstable within a few ticks; the episode terminates ``diverged``, and its
    recording keeps every row up to that tick."""
    config = EnvConfig(scenario=paper, duration_s=0.1, backend="mujoco", gain_range=1000.0)
    env = CarryBallEnv(config, record=True)
    env.reset(seed=0, options={"operator_seed": 7})
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    action[7:] = 1.0  # every Kd0 x 1000
    _, reward, terminated, truncated, info = env.step(action)
    assert terminated and not truncated and info["outcome"] == "diverged"
    assert reward <= -config.max_step_cost * 10  # every step left, this one included
    results = env.results()
    assert results.outcome == "diverged" and results.events[-1]["event"] == "diverged"
    n = results.data.shape[0]
    assert 2 <= n < 11  # diverged within the first agent step of 10 ticks
    assert np.isfinite(results.data[:-1]).all() and np.isfinite(results.extra[:-1]).all()
    assert results.data[-1, 0] == pytest.approx((n - 1) * paper.dt)
    assert results.events[-1]["t"] == pytest.approx(results.data[-1, 0])
