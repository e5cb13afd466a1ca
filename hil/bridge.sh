#!/usr/bin/env bash
# The bridge (nonholo-ctrl drive) streaming (v, omega) setpoints to a rover.
#   hil/bridge.sh --connect URL [--dry-run] [drive options...]
# URL: udpin:0.0.0.0:14551 behind hil/mavproxy-router.sh, /dev/ttyUSB0,57600 straight on a radio,
# udpout:127.0.0.1:14550 against hil/sim-rover.sh. Exit 3: this nonholo-ctrl has no `drive` yet.
set -euo pipefail
source "$(dirname "$0")/common.sh"
[ "${1:-}" = --dry-run ] && { DRY_RUN=1; shift; }
if ! bridge_available; then
    echo "bridge.sh: 'nonholo-ctrl drive' (the bridge) is not in this version of nonholo-ctrl; nothing to drive with"
    [ "${DRY_RUN:-0}" = 1 ] && { printf 'would run:'; printf ' %q' "$NONHOLO_CTRL" drive "$@"; printf '\n'; exit 0; }
    exit 3
fi
run "$NONHOLO_CTRL" drive "$@"
