# Sourced by the hil/ scripts: where the tools are. Override any of them from the environment.
HIL_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$HIL_DIR")"
NONHOLO_CTRL="${NONHOLO_CTRL:-$(command -v nonholo-ctrl || echo "$ROOT/.venv/bin/nonholo-ctrl")}"
MAVPROXY="${MAVPROXY:-$(command -v mavproxy.py || echo "$ROOT/.venv/bin/mavproxy.py")}"
PYTHON="${PYTHON:-$( [ -x "$ROOT/.venv/bin/python" ] && echo "$ROOT/.venv/bin/python" || command -v python3)}"
SIM_VEHICLE="${SIM_VEHICLE:-$(command -v sim_vehicle.py || true)}"

# run CMD...: print it (dry run) or exec it
run() {
    if [ "${DRY_RUN:-0}" = 1 ]; then
        printf 'would run:'; printf ' %q' "$@"; printf '\n'
    else
        exec "$@"
    fi
}

# bridge_available: true when this nonholo-ctrl has the `drive` sub-command (the bridge, a later issue)
bridge_available() {
    "$NONHOLO_CTRL" drive --help >/dev/null 2>&1
}
