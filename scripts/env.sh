# Sourced by every script: the project's venv and a ROS 2 graph that stays on this machine
# unless the user chose otherwise.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PATH="$ROOT/.venv/bin:$PATH"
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
