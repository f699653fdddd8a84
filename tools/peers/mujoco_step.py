"""MuJoCo's raw physics throughput on Gymnasium-Robotics' AdroitHandRelocate-v1.

Prints one JSON object: {"peer": "mujoco", "steps_per_s": ..., "steps": ..., "wall_s": ...}.
Only `mj_step` is timed (no Python env wrapper, no rendering): the peer of `vt-magic bench-sim`.
The controls hold a fixed, seeded random posture command so that the fingers move and touch.
"""
import argparse
import json
import time

import gymnasium as gym
import gymnasium_robotics  # noqa: F401  (registers the Adroit envs)
import mujoco
import numpy as np


def settled_scene(seed):
    """AdroitHandRelocate-v1's model and data after `reset(seed)`, a seeded fixed posture
    command and 200 settling steps (shared with `mujoco_rollout.py`)."""
    gym.register_envs(gymnasium_robotics)
    env = gym.make("AdroitHandRelocate-v1")
    env.reset(seed=seed)
    model, data = env.unwrapped.model, env.unwrapped.data
    rng = np.random.default_rng(seed)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    data.ctrl[:] = lo + rng.uniform(0.3, 0.7, size=lo.shape) * (hi - lo)
    for _ in range(200):  # settle
        mujoco.mj_step(model, data)
    return model, data


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    model, data = settled_scene(a.seed)
    steps, t0 = 0, time.perf_counter()
    while True:
        for _ in range(500):
            mujoco.mj_step(model, data)
        steps += 500
        wall = time.perf_counter() - t0
        if wall >= a.seconds:
            break
    print(json.dumps({"peer": "mujoco", "steps_per_s": steps / wall, "steps": steps,
                      "wall_s": wall, "timestep_s": model.opt.timestep}))


if __name__ == "__main__":
    main()
