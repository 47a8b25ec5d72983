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
# fost_which PKG EXE: the installed executable EXE of package PKG, found through the ament
# index as `ros2 run PKG EXE` finds it (ros2cli is not installable from the PyPI wheels).
fost_which() {
  local pkg=$1 exe=$2 prefix
  local IFS=:
  for prefix in ${AMENT_PREFIX_PATH:-}; do
    if [[ -f $prefix/share/ament_index/resource_index/packages/$pkg && -x $prefix/lib/$pkg/$exe ]]; then
      echo "$prefix/lib/$pkg/$exe"
      return 0
    fi
  done
  echo "no executable $exe of package $pkg on AMENT_PREFIX_PATH; run scripts/setup" >&2
  return 2
}
[[ $_fost_nounset == 1 ]] && set -u
unset _fost_root _fost_venv _fost_nounset
