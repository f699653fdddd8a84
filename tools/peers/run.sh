#!/usr/bin/env bash
# Side-by-side peer benchmark (issue 12 item 1): MuJoCo's raw mj_step on AdroitHandRelocate-v1
# (1 thread; 2 threads through `mujoco.rollout`) against `vt-magic bench-sim`, 1 and 2 threads,
# interleaved (ours, theirs, ours, theirs, …) on the same machine in the same run. Creates a
# throw-away virtual environment, installs the peers from PyPI, prints one JSON object with the
# medians and the ratios. Not part of `cargo test`.
#
# With --train (issue 12 item 4): training throughput instead, `vt-magic bench-train --method
# sappo` against Stable-Baselines3's PPO on AdroitHandRelocate-v1 (tools/peers/sb3_ppo.py), both
# with --threads threads, interleaved; installs stable-baselines3 (and torch) into the venv.
#
#   tools/peers/run.sh [--seconds 5] [--reps 3]
# Each figure comes as the ratio of the medians and as `median_pair_ratio`, the median of the
# interleaved pairs' own ratios (robust to the machine drifting between pairs).
#   tools/peers/run.sh --train [--seconds 30] [--reps 3] [--threads 2]
# PEERS_VENV=DIR reuses a venv made before.
set -euo pipefail
SECONDS_PER=""
REPS=3
TRAIN=0
THREADS=2
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) SECONDS_PER="$2"; shift 2 ;;
    --reps) REPS="$2"; shift 2 ;;
    --train) TRAIN=1; shift ;;
    --threads) THREADS="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ -z "$SECONDS_PER" ]; then
  if [ "$TRAIN" = 1 ]; then SECONDS_PER=30; else SECONDS_PER=5; fi
fi
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
VENV="${PEERS_VENV:-$(mktemp -d)/venv}"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q mujoco gymnasium gymnasium-robotics >&2
fi
PY="$VENV/bin/python"
cargo build --release -q --bin vt-magic --manifest-path "$ROOT/Cargo.toml" >&2
VTM="$ROOT/target/release/vt-magic"
if [ "$TRAIN" = 1 ]; then
  "$PY" -c 'import stable_baselines3' 2>/dev/null || "$VENV/bin/pip" install -q stable-baselines3 >&2
  O=(); T=()
  for _ in $(seq "$REPS"); do
    O+=("$("$VTM" bench-train --method sappo --seconds "$SECONDS_PER" --threads "$THREADS" --json 2>/dev/null \
      | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["env_steps_per_s"])')")
    T+=("$("$PY" "$ROOT/tools/peers/sb3_ppo.py" --seconds "$SECONDS_PER" --threads "$THREADS" \
      | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["env_steps_per_s"])')")
  done
  "$PY" - "${O[*]}" "${T[*]}" "$SECONDS_PER" "$THREADS" <<'PYEOF'
import json, statistics, sys, platform, os
o, t = ([float(x) for x in a.split()] for a in sys.argv[1:3])
m = statistics.median
print(json.dumps({
    "what": "training env steps/s, updates included: vt-magic bench-train --method sappo (grasp env, ball) vs SB3 PPO (AdroitHandRelocate-v1, MuJoCo)",
    "seconds_per_run": float(sys.argv[3]), "threads": int(sys.argv[4]),
    "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
    "ours": o, "sb3": t, "ours_median": m(o), "sb3_median": m(t), "ratio": m(o) / m(t),
    "pair_ratios": [a / b for a, b in zip(o, t)],
    "median_pair_ratio": m([a / b for a, b in zip(o, t)]),
}))
PYEOF
  exit 0
fi
ours() { "$VTM" bench-sim --seconds "$SECONDS_PER" --threads "$1" --json 2>/dev/null \
  | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["physics_steps_per_s"])'; }
theirs1() { "$PY" "$ROOT/tools/peers/mujoco_step.py" --seconds "$SECONDS_PER" \
  | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["steps_per_s"])'; }
# Two threads for MuJoCo: `mujoco.rollout` with 2 threads (tools/peers/mujoco_rollout.py), the
# faster of the two ways the issue allows (2026-12-24: 16–43 % above two `mujoco_step.py`
# processes side by side, which this script used before).
theirs2() { "$PY" "$ROOT/tools/peers/mujoco_rollout.py" --seconds "$SECONDS_PER" --threads 2 \
  | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["steps_per_s"])'; }
O1=(); T1=(); O2=(); T2=()
for _ in $(seq "$REPS"); do
  O1+=("$(ours 1)"); T1+=("$(theirs1)")
  O2+=("$(ours 2)"); T2+=("$(theirs2)")
done
"$PY" - "${O1[*]}" "${T1[*]}" "${O2[*]}" "${T2[*]}" "$SECONDS_PER" <<'PYEOF'
import json, statistics, sys, platform, os
o1, t1, o2, t2 = ([float(x) for x in a.split()] for a in sys.argv[1:5])
m = statistics.median


def summary(o, t):
    # `ratio` is the ratio of the medians; `median_pair_ratio` the median of the interleaved
    # pairs' own ratios (each pair ran back to back, so a slow drift of the machine's speed
    # cancels in it). This machine kind swings ±25 % within a minute: quote both.
    pairs = [a / b for a, b in zip(o, t)]
    return {"ours": o, "mujoco": t, "ours_median": m(o), "mujoco_median": m(t),
            "ratio": m(o) / m(t), "pair_ratios": pairs, "median_pair_ratio": m(pairs),
            "ours_range": [min(o), max(o)], "mujoco_range": [min(t), max(t)]}

print(json.dumps({
    "what": "physics steps/s: vt-magic bench-sim (grasp scene, ball held) vs MuJoCo mj_step (AdroitHandRelocate-v1)",
    "seconds_per_run": float(sys.argv[5]), "machine": platform.processor() or platform.machine(),
    "cores": os.cpu_count(),
    "threads_1": summary(o1, t1),
    "threads_2": summary(o2, t2),
}))
PYEOF
