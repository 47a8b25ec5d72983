# Source this file to enter the built workspace's environment:  source scripts/env.sh
# (venv + install/local_setup.bash; on a system-ROS machine also /opt/ros/jazzy/setup.bash)
_fost_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
_fost_venv=${FOST_VENV:-$_fost_root/.venv}
if [[ ! -f $_fost_root/ros2_ws/install/local_setup.bash ]]; then
  echo "scripts/env.sh: workspace not built; run scripts/setup first" >&2
  return 1 2>/dev/null || exit 1
fi
_fost_nounset=0; [[ $- == *u* ]] && _fost_nounset=1; set +u
# shellcheck disable=SC1091
source "$_fost_venv/bin/activate"
if [[ "$(cat "$_fost_venv/.fost-stamps/mode" 2>/dev/null)" == system ]]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
# The chained install/setup.bash does not work with the wheels; local_setup.bash does.
# shellcheck disable=SC1091
source "$_fost_root/ros2_ws/install/local_setup.bash"
export FOST_ROOT=$_fost_root
# Keep DDS traffic on this machine unless the user chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
[[ $_fost_nounset == 1 ]] && set -u
unset _fost_root _fost_venv _fost_nounset
