#!/usr/bin/env bash
# Full rehearsal on our simulator: start it, run the pre-drive check against it, then the bridge if this version
# has one. Everything started here is stopped on exit.
#   hil/rehearse.sh [--dry-run] [--preflight-only]     (PORT=14560, DURATION=600 by default)
# Exit: the pre-drive check's status; 3 when the bridge is wanted but missing.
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
     --duration "${DURATION:-600}")
check=("$PYTHON" "$HIL_DIR/preflight.py" --connect "udpout:127.0.0.1:$port" --max-speed 1.0)
if [ "${DRY_RUN:-0}" = 1 ]; then
    printf 'would run:'; printf ' %q' "${sim[@]}"; printf ' &\n'
    printf 'would run:'; printf ' %q' "${check[@]}"; printf '\n'
    printf 'would run:'; printf ' %q' "$HIL_DIR/bridge.sh" --connect "udpout:127.0.0.1:$port"; printf '\n'
    exit 0
fi
"${sim[@]}" &
sim_pid=$!
trap 'kill "$sim_pid" 2>/dev/null || true; wait "$sim_pid" 2>/dev/null || true' EXIT
"${check[@]}"
[ "$only" = 1 ] && exit 0
if ! bridge_available; then
    echo "rehearse.sh: 'nonholo-ctrl drive' (the bridge) is not in this version; the pre-drive check passed"
    exit 3
fi
"$NONHOLO_CTRL" drive --connect "udpout:127.0.0.1:$port"
