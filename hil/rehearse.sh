#!/usr/bin/env bash
# Full rehearsal on our simulator: start it (at START, default 0,1,0), run the pre-drive check against it, then
# the bridge parking it at GOAL (default 0,0,0) with the circle law, logging to LOG (default ./rehearsal-log).
# Everything started here is stopped on exit.
#   hil/rehearse.sh [--dry-run] [--preflight-only]     (PORT=14560, DURATION=600 by default)
# Exit: the pre-drive check's status if it fails, else the bridge's; 10 when the bridge is missing.
set -euo pipefail
source "$(dirname "$0")/common.sh"
port="${PORT:-14560}"; only=0
for a in "$@"; do
    case "$a" in
        --dry-run) DRY_RUN=1 ;;
        --preflight-only) only=1 ;;
        *) echo "rehearse.sh: unknown option $a" >&2; exit 2 ;;
    esac
done
sim=("$NONHOLO_CTRL" sim-rover --listen "udpin:127.0.0.1:$port" --param-file "$HIL_DIR/ardupilot-rover.param"
     --start "${START:-0,1,0}" --duration "${DURATION:-600}")
bridge=("$HIL_DIR/bridge.sh" --connect "udpout:127.0.0.1:$port" --law circle --goal "${GOAL:-0,0,0}"
        --position-tolerance 0.05 --heading-tolerance 0.05 --log "${LOG:-rehearsal-log}")
check=("$PYTHON" "$HIL_DIR/preflight.py" --connect "udpout:127.0.0.1:$port" --max-speed 1.0)
if [ "${DRY_RUN:-0}" = 1 ]; then
    printf 'would run:'; printf ' %q' "${sim[@]}"; printf ' &\n'
    printf 'would run:'; printf ' %q' "${check[@]}"; printf '\n'
    printf 'would run:'; printf ' %q' "${bridge[@]}"; printf '\n'
    exit 0
fi
"${sim[@]}" &
sim_pid=$!
trap 'kill "$sim_pid" 2>/dev/null || true; wait "$sim_pid" 2>/dev/null || true' EXIT
"${check[@]}"
[ "$only" = 1 ] && exit 0
if ! bridge_available; then
    echo "rehearse.sh: 'nonholo-ctrl drive' (the bridge) is not in this version; the pre-drive check passed"
    exit 10
fi
"${bridge[@]}"
