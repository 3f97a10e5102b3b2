#!/bin/sh
# Regenerate docs/results (docs/SPEC.md §8 evaluation) in the background and poll it.
#   sh scripts/evaluate.sh            the full run:  dep evaluate --all --out docs/results
#   sh scripts/evaluate.sh --quick    the subset:    dep evaluate --quick --out docs/results/quick
# Data: $DEP_DATA_DIR or ../shared/data. Descriptors are cached ($DEP_CACHE_DIR or the user's
# cache folder; the full run stores ~2.3 GB, so it raises the cap to 4G for itself).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
PY=${VENV:-.venv}/bin/python
if [ "${1:-}" = "--quick" ]; then
    OUT=docs/results/quick; MODE=--quick
else
    OUT=docs/results; MODE=--all
fi
mkdir -p "$OUT"
LOG="$OUT/run.log"
nohup sh -c "/usr/bin/time -f 'wall %e s, peak %M KiB' $PY -m dep_core.evaluation.descriptor_eval $MODE --out $OUT" \
    > "$LOG" 2>&1 &
echo "running (pid $!); log: $LOG"
while kill -0 $! 2>/dev/null; do sleep 30; tail -n 1 "$LOG"; done
tail -n 3 "$LOG"
