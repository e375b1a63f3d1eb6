"""Train a follower policy on ``bimanual/CarryBall-v0`` with PPO, then evaluate it.

Needs the ``[learn]`` extra (Stable-Baselines3, torch on the CPU)::

    .venv/bin/pip install -e '.[learn]'
    .venv/bin/python examples/train_follower.py --timesteps 2000000 --out runs/learn

Training uses the vector environment (``--envs`` followers in one compiled call) on the
default training operators (seeds 100000-199999); the policy is saved as ``OUT/policy.zip``
and evaluated, deterministically, on held-out operators (``--eval-seeds``, default 1-20: the
``human-1`` .. ``human-20`` of ``bimanual compare``, never trained on) against ``pd-ff`` and
``fuzzy-pd-ff`` with the paired statistics of ``compare``. ``OUT/evaluation.json`` holds every
run and the statistics, ``OUT/evaluation.md`` the tables, ``OUT/training.json`` the training's
steps, wall and CPU time and the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from bimanual.envs.config import EnvConfig
from bimanual.envs.evaluate import evaluate, markdown
from bimanual.envs.sb3 import sb3_vec_env


def seeds_of(text: str) -> list[int]:
    """``"1-20"`` -> 1 .. 20; ``"3,5,8"`` -> those."""
    if "-" in text:
        lo, hi = (int(x) for x in text.split("-", 1))
        return list(range(lo, hi + 1))
    return [int(x) for x in text.split(",")]


def parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--timesteps", type=int, default=2_000_000, help="agent steps to train")
    parser.add_argument("--envs", type=int, default=32, help="followers per batch")
    parser.add_argument("--action-mode", default="gains", choices=("gains", "residual"))
    parser.add_argument("--duration", type=float, default=None, help="episode length [s]")
    parser.add_argument("--eval-seeds", default="1-20", help="held-out operator seeds")
    parser.add_argument("--seed", type=int, default=0, help="seed of training and the policy")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--out", type=Path, default=Path("runs/learn"))
    return parser.parse_args()


def train(args: argparse.Namespace, config: EnvConfig) -> tuple[PPO, dict[str, float]]:
    """PPO on the vector env; returns the model and the training's figures."""
    torch.set_num_threads(args.threads)
    env = VecNormalize(sb3_vec_env(args.envs, config), norm_obs=False, norm_reward=True)
    env.seed(args.seed)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=128,  # x envs: one update per 4096 steps
        batch_size=1024,
        n_epochs=5,
        learning_rate=3e-4,
        gamma=0.99,
        gae_lambda=0.95,
        ent_coef=0.0,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": -1.0},
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    load = os.getloadavg()[0]
    wall, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=args.timesteps)
    figures = {
        "timesteps": int(model.num_timesteps),
        "wall_s": time.perf_counter() - wall,
        "cpu_s": time.process_time() - cpu,
        "load_1min_start": load,
        "load_1min_end": os.getloadavg()[0],
        "envs": args.envs,
        "ticks_per_step": env.venv.batch.problem.ticks,
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "stable_baselines3": stable_baselines3.__version__,
    }
    return model, figures


def constant_gains(gain_range: float) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """The fairness checks: every gain held at ``x2`` (the top of the fuzzy controller's
    range, Kp0 + dKp_max = 2 Kp0 in the paper's scenario) and at the top of the action's range
    (``x gain_range``), whatever the state. Does the policy beat merely stiffer gains?"""

    def held(multiplier: float) -> Callable[[np.ndarray], np.ndarray]:
        a = np.full(14, np.log(multiplier) / np.log(gain_range), dtype=np.float32)
        return lambda obs: a

    return {f"gains x{m:g}, constant": held(m) for m in (2.0, gain_range)}


def main() -> None:
    args = parse()
    args.out.mkdir(parents=True, exist_ok=True)
    config = EnvConfig(action_mode=args.action_mode, duration_s=args.duration)
    model, figures = train(args, config)
    model.save(args.out / "policy.zip")
    print(json.dumps(figures, indent=2))
    (args.out / "training.json").write_text(json.dumps(figures, indent=2) + "\n")

    def policy(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    start = time.perf_counter()

    policies = {"ppo": policy}
    if config.action_mode == "gains":
        policies.update(constant_gains(config.gain_range))
    result = evaluate(policies, config, seeds_of(args.eval_seeds))
    result["training"] = figures
    result["evaluation_wall_s"] = time.perf_counter() - start
    (args.out / "evaluation.json").write_text(json.dumps(result, indent=2, default=float) + "\n")
    text = markdown(result)
    (args.out / "evaluation.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
