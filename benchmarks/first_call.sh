#!/bin/bash
# The first call a user waits for: one jaxpursuit command in a fresh process, cold (no
# persistent cache) and with a warm persistent cache, for this checkout and for another one
# (a worktree of an earlier commit), in interleaved rounds.
#
#     benchmarks/first_call.sh OTHER_TREE [PYTHON] [ARGS...]
#
# PYTHON: an interpreter with jaxpursuit's dependencies (default: .venv/bin/python); each
# tree's own jaxpursuit is imported (PYTHONPATH, working directory). ARGS: the command's
# arguments (default: `continue --model paper3d --param eta --from 0.3 --to 1`, one branch
# of the paper's 3-D model with all its events). ROUNDS=K (environment): K rounds of each
# (default 3).
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
OTHER=$(cd "$1" && pwd)
PY=${2:-$HERE/.venv/bin/python}
PY=$(cd "$(dirname "$PY")" && pwd)/$(basename "$PY")  # absolute (the runs start elsewhere)
shift $(( $# < 2 ? $# : 2 ))
ARGS=("$@")
[ "${#ARGS[@]}" -gt 0 ] || ARGS=(continue --model paper3d --param eta --from 0.3 --to 1)
ROUNDS=${ROUNDS:-3}
CACHES=$(mktemp -d)
OUTS=$(mktemp -d)
run() {  # tree cache -> seconds
    (cd "$OUTS" && /usr/bin/time -f "%e" env PYTHONPATH="$1" JAXPURSUIT_CACHE="$2" "$PY" -c \
        "import sys; from jaxpursuit.cli import main; sys.exit(main(sys.argv[1:]))" \
        "${ARGS[@]}" 2>&1 >/dev/null | tail -1)
}
echo "jaxpursuit ${ARGS[*]}"
for r in $(seq "$ROUNDS"); do
    echo "round $r, cold: this $(run "$HERE" off) s, other $(run "$OTHER" off) s"
done
run "$HERE" "$CACHES/this" >/dev/null
run "$OTHER" "$CACHES/other" >/dev/null
for r in $(seq "$ROUNDS"); do
    echo "round $r, warm cache: this $(run "$HERE" "$CACHES/this") s," \
         "other $(run "$OTHER" "$CACHES/other") s"
done
rm -rf "$CACHES" "$OUTS"
