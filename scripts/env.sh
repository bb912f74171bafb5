# Sourced by every script: the project's venv and a ROS 2 graph that stays on this machine
# unless the user chose otherwise.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# A real robot (run_graph.sh --robot real) is another host: the range is then the user's, or
# ROS 2's own default. (A sourced file sees its caller's arguments.)
_real='' _previous=''
for _arg in "$@"; do
  [[ "$_arg" == --robot=real || ( "$_previous" == --robot && "$_arg" == real ) ]] && _real=1
  _previous="$_arg"
done
[[ -n "$_real" ]] || export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _real _previous
export PATH="$ROOT/.venv/bin:$PATH"
# Under LOCALHOST, Fast DDS's shared memory with room for camera frames (docs/architecture.md,
# "Shared memory: a segment with room"); a profile the user named is kept. The nodes choose it
# themselves too (icub_ros.transport); this is for every other process: the recorder, the tests.
if [[ "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" == LOCALHOST ]]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE-$ROOT/config/fastdds.xml}"
fi
export PYTHONUNBUFFERED=1

# Every script answers -h/--help from its own header comment, before any setup or start.
# (A sourced file sees its caller's arguments.)
for _arg in "$@"; do
  if [[ "$_arg" == "-h" || "$_arg" == "--help" ]]; then
    sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"
    exit 0
  fi
  [[ "$_arg" == "--" ]] && break
done
unset _arg
