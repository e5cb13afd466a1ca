#!/usr/bin/env bash
# Our simulated rover with the rig's ArduPilot parameters, standing in for a vehicle.
#   hil/sim-rover.sh [--dry-run] [sim-rover options...]      (LISTEN=udpin:127.0.0.1:14550 by default)
# e.g. hil/sim-rover.sh --autopilot px4 --param-file hil/px4-rover.params --noise 0.01
set -euo pipefail
source "$(dirname "$0")/common.sh"
[ "${1:-}" = --dry-run ] && { DRY_RUN=1; shift; }
params=(--param-file "$HIL_DIR/ardupilot-rover.param")
for a in "$@"; do [ "$a" = --param-file ] && params=(); done
run "$NONHOLO_CTRL" sim-rover --listen "${LISTEN:-udpin:127.0.0.1:14550}" "${params[@]}" "$@"
