# Source me: puts the project venv and the colcon install space on the ROS 2 search paths.
# Works on a machine without a system ROS 2 (PyPI wheels); on a stock Jazzy install, source
# /opt/ros/jazzy/setup.bash first and this adds the workspace on top.
_here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VIRTUAL_ENV="${VIRTUAL_ENV:-$_here/.venv}"
export PATH="$VIRTUAL_ENV/bin:$PATH"
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
if [ -f "$_here/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  . "$_here/install/setup.bash"
fi
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_here/log/ros}"
export MPLBACKEND=Agg
unset _here
