#!/usr/bin/env bash
# One-command setup: creates .venv with pinned dependencies and the project's packages
# (editable), plus .venv-colcon for building ros_ws with colcon. Idempotent: a stamp of
# the inputs' hash lets a second run finish in well under a second.
set -euo pipefail
if [[ " $* " == *" --help "* || " $* " == *" -h "* ]]; then sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0; fi
if [[ $# -gt 0 ]]; then echo "setup.sh: takes no arguments, not '$*' (--help says what it does)" >&2; exit 2; fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON="${PYTHON:-python3}"
VENV="$ROOT/.venv"
COLCON_VENV="$ROOT/.venv-colcon"

# Every package under ros_ws/src is installed: a new package needs no edit here.
packages=(sim)
for dir in ros_ws/src/*/; do [[ -f "$dir/setup.py" ]] && packages+=("${dir%/}"); done

inputs_hash() {
  # Everything that changes what gets installed: the pins and the packages' metadata.
  cat requirements.txt scripts/setup.sh sim/pyproject.toml ros_ws/src/*/setup.py ros_ws/src/*/setup.cfg \
    | sha256sum | cut -d' ' -f1
}

# pip warns about every index folder it skips; keep its real errors, and its exit status.
pip_in() {
  local venv="$1"; shift
  "$venv/bin/python" -m pip --disable-pip-version-check "$@" 2>&1 | { grep -v "is ignored" || true; }
  return "${PIPESTATUS[0]}"
}

# The camera's EGL renderer (sim/icub_sim/egl.py) needs EGL and Mesa's software GL (llvmpipe).
egl_packages=(libegl1 libegl-mesa0 libgl1-mesa-dri)
egl_missing() {
  local p
  for p in "${egl_packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || return 0
  done
  return 1
}
if egl_missing; then
  if [[ "$(id -u)" == 0 ]] && command -v apt-get >/dev/null; then
    echo "setup: installing ${egl_packages[*]} (the EGL renderer)"
    { apt-get install -y -qq --no-install-recommends "${egl_packages[@]}" >/dev/null \
      || { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${egl_packages[@]}" >/dev/null; }; } \
      || { echo "setup: ERROR: apt-get could not install ${egl_packages[*]} (the EGL renderer needs them)" >&2; exit 1; }
  else
    echo "setup: ERROR: the EGL renderer needs the Debian packages ${egl_packages[*]}:" \
         "run 'apt-get install ${egl_packages[*]}' as root" >&2
    exit 1
  fi
fi

want="$(inputs_hash)"
stamp="$VENV/.setup-stamp"
if [[ -x "$VENV/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
  echo "setup: .venv is up to date"
else
  echo "setup: installing into $VENV (first run takes about a minute)"
  [[ -x "$VENV/bin/python" ]] || "$PYTHON" -m venv "$VENV"
  pip_in "$VENV" install --quiet -r requirements.txt
  editable=()
  for p in "${packages[@]}"; do editable+=(-e "$p"); done
  pip_in "$VENV" install --quiet --no-deps --no-build-isolation "${editable[@]}"
  # Fail loudly here rather than in the first test if anything is missing.
  ros_packages=("${packages[@]:1}")
  "$VENV/bin/python" - "${ros_packages[@]##*/}" <<'PY'
import importlib, sys
for mod in ["rclpy", "sensor_msgs.msg", "geometry_msgs.msg", "std_msgs.msg", "pybullet", "icub_models",
            "numpy", "cv2", "torch", "scipy", "matplotlib", "dtaidistance", "tqdm", "pytest",
            "aiohttp", "playwright.sync_api", "icub_sim", *sys.argv[1:]]:
    importlib.import_module(mod)
PY
  echo "$want" > "$stamp"
fi

bash scripts/build_msgs.sh  # the robot driver's messages (yarp_control_msgs), built into .venv

# The fused C++ trainer (grounding_lab/fused.cpp) is compiled once per machine with g++ into
# ~/.cache/grounding_lab; without it training falls back to the slower torch engine.
if ! "$VENV/bin/python" -m grounding_lab.fused >/dev/null; then
  echo "setup: the fused trainer could not be built (no g++?); training will use the torch engine" >&2
fi

colcon_stamp="$COLCON_VENV/.setup-stamp"
colcon_want="colcon-common-extensions==0.3.0"
if [[ -x "$COLCON_VENV/bin/colcon" && -f "$colcon_stamp" && "$(cat "$colcon_stamp")" == "$colcon_want" ]]; then
  :
else
  echo "setup: installing colcon into $COLCON_VENV (its own venv: it pins an older setuptools)"
  [[ -x "$COLCON_VENV/bin/python" ]] || "$PYTHON" -m venv "$COLCON_VENV"
  pip_in "$COLCON_VENV" install --quiet "$colcon_want"
  "$COLCON_VENV/bin/colcon" --help >/dev/null
  echo "$colcon_want" > "$colcon_stamp"
fi

# The viewer's browser tests drive Debian's headless Chromium through playwright (pinned in
# requirements.txt). `playwright install` is never run: its download site is not reachable.
if [[ ! -x /usr/bin/chromium ]]; then
  echo "setup: installing chromium from Debian's packages (the viewer's browser tests use it)"
  sudo=()
  [[ "$(id -u)" -eq 0 ]] || sudo=(sudo -n)
  if ! { "${sudo[@]}" apt-get update -qq \
         && "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }; then
    echo "setup: could not install chromium (needs root); the viewer's browser tests will fail" >&2
  fi
fi
