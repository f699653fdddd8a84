#!/usr/bin/env bash
# A short seeded `train` of each method on the ball into OUTROOT/<method>/ (one approach phase,
# shared through OUTROOT/approach-cache). With compare.sh, the check that a refactor of the
# training code is bit for bit: run it with the binary before and the binary after, then compare.
#   tools/bitcheck/run.sh BIN OUTROOT [methods...]
set -u
BIN=$1; OUT=$2; shift 2
HERE=$(cd "$(dirname "$0")" && pwd)
METHODS=${*:-vt-magic vt-magic-nf vt-magic-mlp sapg sappo vt-sapg vt-sappo vt-matd3}
mkdir -p "$OUT"
for m in $METHODS; do
  rm -rf "${OUT:?}/$m"
  "$BIN" train --method "$m" --object ball --seed 3 --out "$OUT/$m" \
    --config "$HERE/short.toml" --approach-cache "$OUT/approach-cache" --json \
    > "$OUT/$m.json" 2> "$OUT/$m.log" || echo "$m FAILED (log: $OUT/$m.log)"
done
