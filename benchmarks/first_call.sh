#!/bin/bash
# The first call a user waits for: one `jaxpursuit continue` of the paper's 3-D model in a
# fresh process, cold (no persistent cache) and with a warm persistent cache, for this
# checkout and for another one (a worktree of an earlier commit), in interleaved rounds.
#
#     benchmarks/first_call.sh OTHER_TREE [PYTHON]
#
# PYTHON: an interpreter with jaxpursuit's dependencies (default: .venv/bin/python); each
# tree's own jaxpursuit is imported (PYTHONPATH, working directory).
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
OTHER=$(cd "$1" && pwd)
PY=${2:-$HERE/.venv/bin/python}
CACHES=$(mktemp -d)
run() {  # tree cache -> seconds
    (cd "$1" && /usr/bin/time -f "%e" env PYTHONPATH="$1" JAXPURSUIT_CACHE="$2" "$PY" -c \
        "import sys; from jaxpursuit.cli import main; sys.exit(main(sys.argv[1:]))" \
        continue --model paper3d --param eta --from 0.3 --to 1 2>&1 >/dev/null | tail -1)
}
for r in 1 2 3; do
    echo "round $r, cold: this $(run "$HERE" off) s, other $(run "$OTHER" off) s"
done
run "$HERE" "$CACHES/this" >/dev/null
run "$OTHER" "$CACHES/other" >/dev/null
for r in 1 2 3; do
    echo "round $r, warm cache: this $(run "$HERE" "$CACHES/this") s," \
         "other $(run "$OTHER" "$CACHES/other") s"
done
rm -rf "$CACHES"
