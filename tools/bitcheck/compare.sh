#!/usr/bin/env bash
# Compares two OUTROOTs of run.sh: metrics.csv and approach.csv with their wall_s column left out,
# selected.json and every checkpoint (*.safetensors) byte for byte. Exit 1 on any difference.
#   tools/bitcheck/compare.sh OUTROOT_A OUTROOT_B
A=$1; B=$2; rc=0
for d in "$A"/*/; do
  m=$(basename "$d"); [ "$m" = approach-cache ] && continue
  for f in metrics.csv approach.csv; do
    if ! diff <(cut -d, -f2 --complement "$A/$m/$f") <(cut -d, -f2 --complement "$B/$m/$f") > /dev/null; then
      echo "$m $f DIFFERS"; rc=1
    fi
  done
  n=0
  for f in "$A/$m"/*.safetensors; do
    n=$((n + 1))
    cmp -s "$f" "$B/$m/$(basename "$f")" || { echo "$m $(basename "$f") DIFFERS"; rc=1; }
  done
  cmp -s "$A/$m/selected.json" "$B/$m/selected.json" || { echo "$m selected.json DIFFERS"; rc=1; }
  echo "$m: metrics.csv, approach.csv, selected.json and $n checkpoints compared"
done
exit $rc
