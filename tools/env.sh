# Source me: the APES environment (venv, catkin devel space, private ROS_HOME).
# The ROS network settings the caller has already set stay: ROS_MASTER_URI (unset: ROS's http://localhost:11311),
# ROS_HOSTNAME and ROS_IP. Only when neither ROS_HOSTNAME nor ROS_IP is set does this set ROS_HOSTNAME=localhost (one
# computer, nothing reachable from outside). With a second host (recognition on another computer: tools/env-loader.sh,
# object_recognition/launch/second_host_example.launch) set ROS_IP (or ROS_HOSTNAME) to an address the other host
# reaches this one at, on each host, and ROS_MASTER_URI to the robot's master, before sourcing this file.
_APES_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export APES_ROOT="$_APES_ROOT"
export VIRTUAL_ENV="$_APES_ROOT/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export ROS_HOME="${ROS_HOME:-$_APES_ROOT/.ros}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$ROS_HOME/log}"
# An empty one would hide the other: ROS reads ROS_HOSTNAME first, even when it is empty.
[ -n "${ROS_HOSTNAME:-}" ] || unset ROS_HOSTNAME
[ -n "${ROS_IP:-}" ] || unset ROS_IP
if [ -z "${ROS_HOSTNAME:-}" ] && [ -z "${ROS_IP:-}" ]; then
  export ROS_HOSTNAME=localhost
fi
export PYTHONDONTWRITEBYTECODE=1
mkdir -p "$ROS_HOME"
if [ "${1:-}" != "--no-devel" ] && [ -f "$_APES_ROOT/devel/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_APES_ROOT/devel/setup.bash"
fi
unset _APES_ROOT
