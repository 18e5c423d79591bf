#!/usr/bin/env bash
# Behaviour kept byte for byte: run every scenario file and `experiment all --quick` from one
# checkout, to compare with another's (benchmarks/byte_for_byte_compare.py).
# usage: benchmarks/byte_for_byte.sh SRC OUT [PYTHON]
#   SRC: a checkout (e.g. `git archive COMMIT | tar -x -C SRC`); OUT: a new folder;
#   PYTHON: an interpreter with seapot's dependencies (default: python3). SRC is imported
#   through PYTHONPATH, so one venv serves both checkouts.
set -uo pipefail
SRC=$(cd "$1" && pwd); OUT=$2; PY=${3:-python3}
rm -rf "$OUT"; mkdir -p "$OUT/scenarios"
cd "$SRC"
for f in scenarios/*.toml; do
  n=$(basename "$f" .toml)
  PYTHONPATH="$SRC" "$PY" -m seapot.cli run "$f" --quick --no-progress --out "$OUT/scenarios/$n" \
    > "$OUT/scenarios/$n.stdout" 2> "$OUT/scenarios/$n.stderr"
  echo "$n rc=$?"
done
PYTHONPATH="$SRC" "$PY" -m seapot.cli experiment all --quick --no-progress --out "$OUT/experiment" \
  > "$OUT/experiment.stdout" 2>&1
echo "experiment rc=$?"
