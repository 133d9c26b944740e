# Source me: the APES environment (venv, catkin devel space, private ROS_HOME, ROS_HOSTNAME=localhost).
_APES_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export APES_ROOT="$_APES_ROOT"
export VIRTUAL_ENV="$_APES_ROOT/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export ROS_HOME="${ROS_HOME:-$_APES_ROOT/.ros}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$ROS_HOME/log}"
export ROS_HOSTNAME=localhost
export PYTHONDONTWRITEBYTECODE=1
mkdir -p "$ROS_HOME"
if [ "${1:-}" != "--no-devel" ] && [ -f "$_APES_ROOT/devel/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_APES_ROOT/devel/setup.bash"
fi
unset _APES_ROOT
