"""MuJoCo's multi-threaded physics throughput on Gymnasium-Robotics' AdroitHandRelocate-v1:
`mujoco.rollout` with `nthread` threads, one rollout (its own MjData) per thread.

Prints one JSON object: {"peer": "mujoco-rollout", "threads": T, "steps_per_s": ..., ...}.
The same scene, seeded controls and settling as `mujoco_step.py`; each chunk of `--chunk` steps
per thread continues from the state the last one ended in. This is the peer of
`vt-magic bench-sim --threads T` for T > 1: measured on 2026-12-24 it was 16–43 % faster than
two `mujoco_step.py` processes side by side (which the script used before).
"""
import argparse
import json
import time
import warnings

import mujoco
import numpy as np
from mujoco import rollout

from mujoco_step import settled_scene


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--chunk", type=int, default=2000, help="steps per thread per rollout call")
    a = p.parse_args()
    warnings.filterwarnings("ignore")
    model, data = settled_scene(a.seed)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    n = a.threads
    datas = [mujoco.MjData(model) for _ in range(n)]
    init = np.tile(state, (n, 1))
    ctrl = np.tile(data.ctrl, (n, a.chunk, 1))
    steps, wall = 0, 0.0
    with rollout.Rollout(nthread=n) as r:
        while wall < a.seconds:
            t0 = time.perf_counter()
            states, _ = r.rollout([model] * n, datas, init, ctrl, nstep=a.chunk)
            wall += time.perf_counter() - t0
            steps += n * a.chunk
            init = states[:, -1, :].copy()
    print(json.dumps({"peer": "mujoco-rollout", "threads": n, "steps_per_s": steps / wall,
                      "steps": steps, "wall_s": wall, "timestep_s": model.opt.timestep}))


if __name__ == "__main__":
    main()
