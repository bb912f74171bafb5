#!/usr/bin/env bash
# The demo: the simulated iCub looks at a KNIFE on its table.
#   scripts/demo.sh [OUT.png]      (default out/demo_frame.png)
# Sets up the venv, starts icub_bridge, places the KNIFE, moves the right hand home, saves
# the head camera's frame as a PNG, and stops the bridge by its PID.
# Later issues add the language part (say "USE KNIFE", watch the arm) after step 3.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
FRAME="${1:-$ROOT/out/demo_frame.png}"
LOG_DIR="${DEMO_LOG_DIR:-$ROOT/out/logs}"

bash "$ROOT/scripts/setup.sh"
mkdir -p "$LOG_DIR"

# 1. The bridge: physics, camera and topics. Stopped on any exit, by its own PID.
"$ROOT/.venv/bin/icub_bridge" >"$LOG_DIR/icub_bridge.log" 2>&1 &
BRIDGE_PID=$!
stop_bridge() {
  trap - EXIT INT TERM
  if kill -0 "$BRIDGE_PID" 2>/dev/null; then
    kill -INT "$BRIDGE_PID"
    for _ in $(seq 50); do kill -0 "$BRIDGE_PID" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$BRIDGE_PID" 2>/dev/null || true
  fi
  wait "$BRIDGE_PID" 2>/dev/null || true
  echo "demo: bridge stopped"
}
trap stop_bridge EXIT INT TERM
echo "demo: started icub_bridge (pid $BRIDGE_PID, log $LOG_DIR/icub_bridge.log)"

# 2-3. A KNIFE on the table, the hand at home, one frame of what the iCub sees.
if ! "$ROOT/.venv/bin/icub_snapshot" --place KNIFE --home --out "$FRAME" --timeout 60; then
  echo "demo: failed; the bridge said:" >&2
  tail -n 20 "$LOG_DIR/icub_bridge.log" >&2
  exit 1
fi
echo "demo: the iCub's view of the table is in $FRAME"
