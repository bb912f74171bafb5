# Sourced by every script: the project's venv and a ROS 2 graph that stays on this machine
# unless the user chose otherwise.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PATH="$ROOT/.venv/bin:$PATH"
export PYTHONUNBUFFERED=1
