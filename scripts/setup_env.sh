#!/usr/bin/env bash
# Create or update the virtualenv .venv/ at the repository root with everything the suite needs:
# pinned ROS 2 Jazzy wheels, numpy/scipy/rosbags/pytest (requirements.txt), brachiation_msgs built
# with cmake + rosidl and installed into the venv prefix, and our Python packages in editable mode.
# Each step runs only when its inputs changed (content hashes kept in .venv/.stamps/), so a second
# run takes about a second.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=$ROOT/.venv
STAMPS=$VENV/.stamps
PYTHON=${PYTHON:-python3}
PY_PACKAGES=(brachiation_model brachiation_common brachiation_sim brachiation_estimator brachiation_control
             brachiation_experiments brachiation_benchmark brachiation_planner)

log() { printf '[setup] %s\n' "$*"; }
digest() { cat "$@" | sha256sum | cut -d' ' -f1; }
fresh() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
mark() { mkdir -p "$STAMPS"; printf '%s' "$2" > "$STAMPS/$1"; }

if [ ! -x "$VENV/bin/python" ]; then
  version=$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
  if [ "$version" != "3.11" ]; then
    echo "[setup] error: the ROS 2 Jazzy wheels on PyPI are built for CPython 3.11; $PYTHON is $version." >&2
    echo "[setup] Set PYTHON=/path/to/python3.11 and re-run." >&2
    exit 1
  fi
  log "creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi

req=$(digest requirements.txt)
if ! fresh requirements "$req"; then
  log "installing pinned requirements (first run: about a minute)"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt 2>&1 \
    | { grep -v 'is ignored' || true; }
  mark requirements "$req"
  rm -f "$STAMPS/msgs"   # new ROS wheels: rebuild the messages against them
fi

msgs=$(digest requirements.txt $(find src/brachiation_msgs -type f | sort))
if ! fresh msgs "$msgs"; then
  log "building brachiation_msgs (cmake + rosidl) into the venv"
  build=$(mktemp -d)
  trap 'rm -rf "$build"' EXIT
  export AMENT_PREFIX_PATH=$VENV
  if ! { cmake -S src/brachiation_msgs -B "$build" -DCMAKE_PREFIX_PATH="$VENV" \
           -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$VENV/bin/python3" \
           -DBUILD_TESTING=OFF \
         && cmake --build "$build" -j "$(nproc)" \
         && cmake --install "$build"; } > "$build/log.txt" 2>&1; then
    tail -40 "$build/log.txt" >&2
    echo "[setup] error: building brachiation_msgs failed (log above)" >&2
    exit 1
  fi
  mark msgs "$msgs"
fi

pkgs=$(digest $(for p in "${PY_PACKAGES[@]}"; do echo src/$p/setup.py src/$p/setup.cfg src/$p/package.xml; done))
if ! fresh packages "$pkgs"; then
  log "installing our Python packages in editable mode"
  args=()
  for p in "${PY_PACKAGES[@]}"; do args+=(-e "src/$p"); done
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
    "${args[@]}" 2>&1 | { grep -v 'is ignored' || true; }
  mark packages "$pkgs"
fi

# The numba kernels (docs/kernels.md): compiled into their on-disk cache here, once per change of
# their sources, so that no test, node or benchmark worker pays the compilation (~30 s) itself.
kernels=$(digest requirements.txt src/brachiation_model/brachiation_model/{dynamics,integration,compiled}.py \
  src/brachiation_estimator/brachiation_estimator/filter_kernel.py \
  src/brachiation_control/brachiation_control/riccati_kernel.py)
if ! fresh kernels "$kernels"; then
  log "compiling the numba kernels into their cache (about 30 s)"
  "$VENV/bin/python" -c 'from brachiation_model import kernels; kernels.compile_all()'
  mark kernels "$kernels"
fi

"$VENV/bin/python" -c 'import rclpy, brachiation_msgs.msg, brachiation_model' \
  || { echo "[setup] error: the venv does not import rclpy / brachiation_msgs" >&2; exit 1; }
log "ready: $VENV"
