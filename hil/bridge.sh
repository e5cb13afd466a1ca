#!/usr/bin/env bash
# The bridge (nonholo-ctrl drive) streaming (v, omega) setpoints to a rover.
#   hil/bridge.sh [--dry-run] --connect URL [drive options...]     (--dry-run here: print the command only)
# URL: udpin:127.0.0.1:14551 behind hil/mavproxy-router.sh, /dev/ttyUSB0,57600 straight on a radio,
# udpout:127.0.0.1:14550 against hil/sim-rover.sh. Exit: the bridge's (`nonholo-ctrl drive --help`: 0 goal
# reached, 2 bad option, 3-9 vehicle and link faults, 128+N signal N); 10 when this nonholo-ctrl has no `drive`.
set -euo pipefail
source "$(dirname "$0")/common.sh"
[ "${1:-}" = --dry-run ] && { DRY_RUN=1; shift; }
if [ "${DRY_RUN:-0}" != 1 ] && ! bridge_available; then
    echo "bridge.sh: 'nonholo-ctrl drive' (the bridge) is not in this version of nonholo-ctrl; nothing to drive with"
    exit 10
fi
run "$NONHOLO_CTRL" drive "$@"
