#!/usr/bin/env bash
# Builds the robot driver's interface package (ros_ws/interfaces/yarp_control_msgs) with cmake,
# g++ and the rosidl wheels of .venv, and installs it into .venv itself: its Python module into
# site-packages, its libraries into .venv/lib, where the ROS wheels look for theirs. Called by
# scripts/setup.sh; idempotent: a stamp of its inputs' hash makes a second run instant.
# Usage: scripts/build_msgs.sh [--force]
set -euo pipefail
if [[ " $* " == *" --help "* || " $* " == *" -h "* ]]; then sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0; fi
for arg in "$@"; do
  [[ "$arg" == --force ]] || { echo "build_msgs: unknown option '$arg' (usage: scripts/build_msgs.sh [--force])" >&2; exit 2; }
done
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
SOURCE="$ROOT/ros_ws/interfaces/yarp_control_msgs"
BUILD="$ROOT/build/yarp_control_msgs"
[[ -x "$VENV/bin/python" ]] || { echo "build_msgs: no .venv (run scripts/setup.sh first)" >&2; exit 2; }
for tool in cmake g++; do
  command -v "$tool" >/dev/null || { echo "build_msgs: $tool is needed (apt-get install cmake g++)" >&2; exit 2; }
done

want="$(cat "$0" "$SOURCE"/CMakeLists.txt "$SOURCE"/package.xml "$SOURCE"/msg/*.msg "$SOURCE"/srv/*.srv \
        | sha256sum | cut -d' ' -f1)"
stamp="$VENV/.yarp_control_msgs-stamp"
up_to_date() {
  [[ " $* " != *" --force "* && -f "$stamp" && "$(cat "$stamp")" == "$want" ]] \
    && "$VENV/bin/python" -c 'import yarp_control_msgs.msg' 2>/dev/null
}
up_to_date "$@" && exit 0  # silently: every script's setup passes through here
# Scripts started together (the CLI tests start many) each run setup: one builds, the others
# wait for it and find the package up to date.
exec 9>"$VENV/.yarp_control_msgs.lock"
flock 9
up_to_date "$@" && exit 0

echo "build_msgs: building yarp_control_msgs into $VENV (about a minute)"
start=$SECONDS
rm -rf "$BUILD"
mkdir -p "$BUILD"
log="$BUILD/build.log"
# The wheels' CMake files are found through the venv prefix; the generators are Python, run by
# the venv's interpreter. The wheels' exported targets name include folders of the machine they
# were built on: CMake warns at generate time, and the build does not need them.
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export PATH="$VENV/bin:$PATH"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=  # let the venv's Python set its library path itself
if ! { cmake -S "$SOURCE" -B "$BUILD" -DCMAKE_BUILD_TYPE=None -DBUILD_TESTING=OFF \
         -DCMAKE_PREFIX_PATH="$VENV" -DCMAKE_INSTALL_PREFIX="$VENV" \
         -DPython3_EXECUTABLE="$VENV/bin/python" -DPYTHON_EXECUTABLE="$VENV/bin/python" \
       && cmake --build "$BUILD" -j "$(nproc)" && cmake --install "$BUILD"; } >"$log" 2>&1; then
  echo "build_msgs: the build failed; the last lines of $log:" >&2
  tail -n 25 "$log" >&2
  exit 1
fi
"$VENV/bin/python" -c 'import yarp_control_msgs.msg, yarp_control_msgs.srv' \
  || { echo "build_msgs: built, but the venv's Python cannot import yarp_control_msgs" >&2; exit 1; }
echo "$want" > "$stamp"
echo "build_msgs: yarp_control_msgs built and installed in $((SECONDS - start)) s"
