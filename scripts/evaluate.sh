#!/bin/sh
# Regenerate docs/results (docs/SPEC.md §8 evaluation) in the background and poll it.
#   sh scripts/evaluate.sh [--data DIR]            the full run: dep evaluate --all --out docs/results
#   sh scripts/evaluate.sh [--data DIR] --quick    the subset:   dep evaluate --quick --out docs/results/quick
# Data: --data DIR, else $DEP_DATA_DIR, else ../shared/data beside the repository (the same rule
# as the benchmarks, bench/datadir.py; docs/DATASETS.md). Descriptors are cached ($DEP_CACHE_DIR
# or the user's cache folder; the full run stores ~2.3 GB, so it raises the cap to 4G for itself).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
PY=${VENV:-.venv}/bin/python
DATA=${DEP_DATA_DIR:-$ROOT/../shared/data}
OUT=docs/results; MODE=--all
while [ $# -gt 0 ]; do
    case "$1" in
        --quick) OUT=docs/results/quick; MODE=--quick ;;
        --data) [ $# -ge 2 ] || { echo "evaluate.sh: --data needs a folder" >&2; exit 2; }
                DATA=$2; shift ;;
        *) echo "evaluate.sh: unknown argument '$1' (use --quick, --data DIR)" >&2; exit 2 ;;
    esac
    shift
done
mkdir -p "$OUT"
LOG="$OUT/run.log"
nohup /usr/bin/time -f 'wall %e s, peak %M KiB' "$PY" -m dep_core evaluate $MODE \
    --data "$DATA" --out "$OUT" > "$LOG" 2>&1 &
echo "running (pid $!); log: $LOG"
while kill -0 $! 2>/dev/null; do sleep 30; tail -n 1 "$LOG"; done
tail -n 3 "$LOG"
