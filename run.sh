#!/usr/bin/env bash
# One entry point: creates ./.venv on first use, installs what the job needs, then runs it.
# The demo installs the project alone (its runtime dependencies); every other job adds the test and docs extras
# (the independent peers: MAVProxy, MAVSDK, DroneKit, libcosim, fmutool, pythonfmu, ...; Sphinx, mypy).
#   bash run.sh demo [OUTDIR] [--quick]   the thesis experiments: figures + summary (default ./nonholo-out)
#   bash run.sh test [PYTEST ARGS]        the default test suite (what CI runs; without arguments in 3 processes)
#   bash run.sh slow                      the long studies marked 'slow'
#   bash run.sh bench posture [OUTDIR]    benchmarks
#   bash run.sh readme [--check] [--timings] [SOURCE ...]   rerun the commands the README quotes, rewrite its numbers
#   bash run.sh docs [SPHINX ARGS]        the Sphinx site (API, gallery, CLI reference) into docs/_build/html, -W
set -euo pipefail
cd "$(dirname "$0")"
venv="${NONHOLO_VENV:-.venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
job="${1:-}"
shift || true
case "$job" in
    demo) extra=base; target='.' ;;
    *) extra=test; target='.[test,docs]' ;;  # the tests build the docs and type-check the package too
esac
stamp="$venv/.installed-$(sha1sum < pyproject.toml | cut -c1-12)"
# the test install contains the base install
if [ ! -f "$stamp-$extra" ] && [ ! -f "$stamp-test" ]; then
    "$venv/bin/python" -m pip install -q --upgrade pip
    "$venv/bin/python" -m pip install -q -e "$target"
    touch "$stamp-$extra"
fi
export MPLBACKEND=Agg
case "$job" in
    demo)  exec "$venv/bin/nonholo-ctrl" demo "$@" ;;
    test)  # no arguments: the whole default suite as a few pytest processes side by side (tests/shards.py)
           if [ $# -eq 0 ]; then exec "$venv/bin/python" tests/shards.py; fi
           exec "$venv/bin/python" -m pytest -q "$@" ;;
    slow)  exec "$venv/bin/python" -m pytest -q -m slow "$@" ;;
    bench) exec "$venv/bin/nonholo-ctrl" bench "$@" ;;
    readme) exec "$venv/bin/python" tests/readme_numbers.py "$@" ;;
    docs)  exec "$venv/bin/python" -m sphinx -b html -W --keep-going docs docs/_build/html "$@" ;;
    *) echo "usage: bash run.sh demo|test|slow|bench|readme|docs ..." >&2; exit 2 ;;
esac
