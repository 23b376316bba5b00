#!/usr/bin/env bash
# Compile time of the 6 kernel variants `reproduce` needs (3 architectures x all-lanes and
# active-lanes, float32, curve sensors), each with an empty NUMBA_CACHE_DIR, one after the other:
# a checkout of fa8003d (each variant in its own process, as its run_lives compiled them)
# against this tree's `anticipate compile`; the yardstick before and after.
#
#   scripts/compile_compare.sh ../base        # ../base: `git worktree add ../base fa8003d`
set -euo pipefail
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
  echo "usage: $0 PATH-TO-A-FA8003D-CHECKOUT"; sed -n '2,5p' "$0" | cut -c3-; exit 0
fi
BASE=${1:?usage: $0 PATH-TO-A-FA8003D-CHECKOUT}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=${PYTHON:-$ROOT/.venv/bin/python}
Y=$ROOT/scripts/yardstick.py
y0=$($PY "$Y" | tail -1)
d1=$(mktemp -d); d2=$(mktemp -d)
t0=$(date +%s.%N)
for a in aaa autoteaching reactive; do for f in True False; do
  NUMBA_CACHE_DIR=$d1 PYTHONPATH=$BASE/src $PY -c \
    "from anticipate import lifetime; lifetime._warm('$a', 0, 'float32', $f)"
done; done
t1=$(date +%s.%N)
NUMBA_CACHE_DIR=$d2 PYTHONPATH=$ROOT/src $PY -m anticipate.cli compile \
  --archs aaa,autoteaching,reactive --json | tail -1
t2=$(date +%s.%N)
y1=$($PY "$Y" | tail -1)
echo "yardstick before: $y0"
echo "yardstick after:  $y1"
echo "fa8003d, 6 variants: $(echo "$t1 - $t0" | bc) s"
echo "anticipate compile, 6 variants: $(echo "$t2 - $t1" | bc) s"
rm -rf "$d1" "$d2"
