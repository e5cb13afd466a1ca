#!/usr/bin/env bash
# One entry point: creates ./.venv on first use, installs the project with its test extra, then runs a job.
#   bash run.sh demo [OUTDIR] [--quick]   the thesis experiments: figures + summary (default ./nonholo-out)
#   bash run.sh test [PYTEST ARGS]        the default test suite (what CI runs)
#   bash run.sh slow                      the long studies marked 'slow'
#   bash run.sh bench posture [OUTDIR]    benchmarks
#   bash run.sh readme [--check] [--timings] [SOURCE ...]   rerun the commands the README quotes, rewrite its numbers
set -euo pipefail
cd "$(dirname "$0")"
venv="${NONHOLO_VENV:-.venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
stamp="$venv/.installed-$(cat pyproject.toml | sha1sum | cut -c1-12)"
if [ ! -f "$stamp" ]; then
    "$venv/bin/python" -m pip install -q --upgrade pip
    "$venv/bin/python" -m pip install -q -e '.[test]'
    touch "$stamp"
fi
export MPLBACKEND=Agg
job="${1:-}"
shift || true
case "$job" in
    demo)  exec "$venv/bin/nonholo-ctrl" demo "$@" ;;
    test)  exec "$venv/bin/python" -m pytest -q "$@" ;;
    slow)  exec "$venv/bin/python" -m pytest -q -m slow "$@" ;;
    bench) exec "$venv/bin/nonholo-ctrl" bench "$@" ;;
    readme) exec "$venv/bin/python" tests/readme_numbers.py "$@" ;;
    *) echo "usage: bash run.sh demo|test|slow|bench|readme ..." >&2; exit 2 ;;
esac
