#!/usr/bin/env bash
# ArduPilot SITL (sim_vehicle.py -v Rover, skid-steer frame, the rig's parameters) with MAVProxy forwarding to the
# bridge on udp 14551; connect the bridge with hil/bridge.sh --connect udpin:127.0.0.1:14551.
#   hil/ardupilot-sitl.sh [--dry-run] [--standin] [extra sim_vehicle.py options...]
# sim_vehicle.py comes with an ArduPilot checkout (Tools/autotest). Without it, --standin runs our simulator on
# SITL's port instead (LISTEN=tcpin:127.0.0.1:5760 by default); otherwise exit 3.
set -euo pipefail
source "$(dirname "$0")/common.sh"
standin=0; extra=()
for a in "$@"; do
    case "$a" in
        --dry-run) DRY_RUN=1 ;;
        --standin) standin=1 ;;
        *) extra+=("$a") ;;
    esac
done
sitl=("${SIM_VEHICLE:-sim_vehicle.py}" -v Rover -f rover-skid --add-param-file="$HIL_DIR/ardupilot-rover.param"
      --out=udp:127.0.0.1:14551 "${extra[@]}")
if [ "$standin" = 1 ]; then
    echo "ardupilot-sitl.sh: our simulator stands in for SITL"
    run "$NONHOLO_CTRL" sim-rover --listen "${LISTEN:-tcpin:127.0.0.1:5760}" --param-file "$HIL_DIR/ardupilot-rover.param" "${extra[@]}"
fi
if [ -z "$SIM_VEHICLE" ]; then
    echo "ardupilot-sitl.sh: sim_vehicle.py not found (it ships with an ArduPilot checkout: Tools/autotest);"\
         "use --standin to rehearse on our simulator"
    [ "${DRY_RUN:-0}" = 1 ] && { printf 'would run:'; printf ' %q' "${sitl[@]}"; printf '\n'; exit 0; }
    exit 3
fi
run "${sitl[@]}"
