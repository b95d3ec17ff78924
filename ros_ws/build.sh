#!/usr/bin/env bash
# Build the colcon workspace ros_ws/ with the venv's colcon and Python (`make ros-build`).
#
# ros_ws/src/<pkg> are symlinks to the four ament_python packages at the repository root.
# --symlink-install links the sources into install/ instead of copying them, so edits need no
# rebuild. Afterwards, `. ros_ws/install/setup.bash` and the executables are the files
# `ros2 run` would start: ros_ws/install/<pkg>/lib/<pkg>/<exe>.
set -euo pipefail
WS="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$WS")"
VENV="${SANGO_VENV:-$ROOT/.venv}"
if [ ! -x "$VENV/bin/colcon" ]; then
    echo "error: $VENV/bin/colcon not found; run 'make setup' first" >&2
    exit 2
fi
export PATH="$VENV/bin:$PATH"
mkdir -p "$WS/src"
for pkg in sango_msgs_py sango_sim sango_grouping sango_policy; do
    [ -e "$WS/src/$pkg" ] || ln -sfn "../../$pkg" "$WS/src/$pkg"
done
cd "$WS"
colcon build --symlink-install --base-paths src --event-handlers console_cohesion- \
    "$@"
echo "built: . $WS/install/setup.bash; then e.g. $WS/install/sango_sim/lib/sango_sim/sim_node"
