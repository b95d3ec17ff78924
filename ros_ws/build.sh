#!/usr/bin/env bash
# Build the colcon workspace ros_ws/ with the venv's colcon and Python (`make ros-build`).
#
# ros_ws/src holds the ROS packages: the three node packages, sango_bringup and sango_tools,
# and sango_msgs_py (a link to the folder at the repository root). The core libraries are pip
# packages the venv already has. --symlink-install links the sources into install/ so edits
# need no rebuild (pass --no-symlink to copy them, as a release build does). Afterwards,
# `. ros_ws/install/setup.bash` and the executables are the files `ros2 run` starts:
# ros_ws/install/<pkg>/lib/<pkg>/<exe>.
set -euo pipefail
WS="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$WS")"
VENV="${SANGO_VENV:-$ROOT/.venv}"
if [ ! -x "$VENV/bin/colcon" ]; then
    echo "error: $VENV/bin/colcon not found; run 'make setup' first" >&2
    exit 2
fi
export PATH="$VENV/bin:$PATH"
LINK=(--symlink-install)
if [ "${1:-}" = "--no-symlink" ]; then LINK=(); shift; fi
[ -e "$WS/src/sango_msgs_py" ] || ln -sfn ../../sango_msgs_py "$WS/src/sango_msgs_py"
cd "$WS"
colcon build "${LINK[@]}" --base-paths src --event-handlers console_cohesion- "$@"
echo "built: . $WS/install/setup.bash; then e.g. $WS/install/sango_sim/lib/sango_sim/sim_node"
