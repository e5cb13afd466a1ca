#!/usr/bin/env bash
# MAVProxy between the vehicle and its clients: the bridge on 14551 and a ground station on 14552.
#   hil/mavproxy-router.sh --master URL [--out URL]... [--dry-run]
# The vehicle: /dev/ttyUSB0,57600 (telemetry radio), /dev/ttyACM0,115200 (USB), tcp:127.0.0.1:5760 (SITL),
# udpout:127.0.0.1:14550 (hil/sim-rover.sh). MAVProxy runs headless; it requests no streams (--streamrate=-1):
# the bridge asks for what it needs with SET_MESSAGE_INTERVAL.
set -euo pipefail
source "$(dirname "$0")/common.sh"
master=""; outs=()
while [ $# -gt 0 ]; do
    case "$1" in
        --master) master="$2"; shift 2 ;;
        --out) outs+=("--out=$2"); shift 2 ;;
        --dry-run) DRY_RUN=1; shift ;;
        *) echo "mavproxy-router.sh: unknown option $1" >&2; exit 2 ;;
    esac
done
[ -n "$master" ] || { echo "mavproxy-router.sh: --master URL is required" >&2; exit 2; }
[ ${#outs[@]} -gt 0 ] || outs=(--out=udp:127.0.0.1:14551 --out=udp:127.0.0.1:14552)
run "$PYTHON" "$MAVPROXY" "--master=$master" "${outs[@]}" --daemon --non-interactive --streamrate=-1
