"""SB3-PPO's training throughput on Gymnasium-Robotics' AdroitHandRelocate-v1 (MuJoCo).

The peer of `vt-magic bench-train --method sappo` (issue 12 item 4): Stable-Baselines3's PPO at
its defaults (MlpPolicy, n_steps 2048, batch 64, 10 epochs; CPU torch), trained for `--seconds`
wall seconds, updates included. `--threads T` is how an SB3 user spends T cores: T env processes
(SubprocVecEnv) when T > 1, and torch on one thread (measured on a loaded 2-core machine: one env
with torch on 2 threads ran 87 env steps/s, on 1 thread 464). The Adroit env steps MuJoCo 5
times per env step (frame_skip 5), as our grasp env steps the physics 5 times per control step.

Prints one JSON object: {"peer": "sb3-ppo", "env_steps_per_s": ..., "env_steps": ..., ...}.
"""
import argparse
import json
import time

import gymnasium as gym
import gymnasium_robotics  # noqa: F401  (registers the Adroit envs)
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv


class StopAfter(BaseCallback):
    """Stops training after `seconds` of wall time, counting env steps from its start."""

    def __init__(self, seconds):
        super().__init__()
        self.seconds = seconds
        self.t0 = None
        self.n0 = 0

    def _on_training_start(self):
        self.t0 = time.perf_counter()
        self.n0 = self.num_timesteps

    def _on_step(self):
        return time.perf_counter() - self.t0 < self.seconds


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    torch.set_num_threads(1)
    gym.register_envs(gymnasium_robotics)
    if a.threads > 1:
        env = make_vec_env("AdroitHandRelocate-v1", n_envs=a.threads, seed=a.seed,
                           vec_env_cls=SubprocVecEnv)
    else:
        env = gym.make("AdroitHandRelocate-v1")
    model = PPO("MlpPolicy", env, seed=a.seed, device="cpu", verbose=0)
    cb = StopAfter(a.seconds)
    model.learn(total_timesteps=10**9, callback=cb)
    wall = time.perf_counter() - cb.t0
    steps = model.num_timesteps - cb.n0
    print(json.dumps({"peer": "sb3-ppo", "env_steps_per_s": steps / wall, "env_steps": steps,
                      "wall_s": wall, "threads": a.threads,
                      "torch": torch.__version__}))


if __name__ == "__main__":  # (SubprocVecEnv re-imports this file in its workers)
    main()
