#!/usr/bin/env bash
# One-command set-up of the pip-only environment: .venv with the pinned ROS 2 Jazzy wheels,
# the oval_interfaces package built from msg_schemas/ and installed into it, and oval_ros
# installed non-editably (console scripts on PATH and in .venv/lib/oval_ros/ for ros2 run).
# Each stage is skipped when its inputs have not changed, so a second run takes seconds.
set -euo pipefail
# Nothing here talks DDS, but any ROS import stays on this machine all the same.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
venv="${OVAL_VENV:-$root/.venv}"
python="${PYTHON:-python3.11}"
command -v "$python" >/dev/null || python=python3
build="$root/build"

hash_of() { cat "$@" | sha256sum | cut -d' ' -f1; }
stage_done() { [ -f "$venv/.oval-$1" ] && [ "$(cat "$venv/.oval-$1")" = "$2" ]; }
mark_done() { echo "$2" > "$venv/.oval-$1"; }

for tool in cmake g++; do
  command -v "$tool" >/dev/null || { echo "setup: $tool is missing (apt-get install cmake g++)" >&2; exit 1; }
done

# 1. Virtual environment with pinned requirements.
req_hash=$(hash_of requirements.txt)
if ! stage_done requirements "$req_hash"; then
  echo "setup: creating $venv and installing requirements.txt"
  [ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r requirements.txt 2>&1 \
    | { grep -v "is ignored: it is neither a file nor a directory" || true; }
  mark_done requirements "$req_hash"
fi
export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv"

# 2. Interface package from msg_schemas/ (rosidl), installed into the venv prefix.
if_hash=$(hash_of cmake/drop_missing_include_dirs.cmake $(find msg_schemas -type f | sort) \
  <(echo "$req_hash"))
if ! stage_done interfaces "$if_hash"; then
  echo "setup: building oval_interfaces (msg_schemas/)"
  rm -rf "$build/oval_interfaces"
  cmake -S msg_schemas -B "$build/oval_interfaces" -DCMAKE_INSTALL_PREFIX="$venv" \
    -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF \
    -DCMAKE_PROJECT_INCLUDE="$root/cmake/drop_missing_include_dirs.cmake" > "$venv/.oval-if.log"
  cmake --build "$build/oval_interfaces" -j"$(nproc)" >> "$venv/.oval-if.log"
  cmake --install "$build/oval_interfaces" >> "$venv/.oval-if.log"
  mark_done interfaces "$if_hash"
fi

# 3. This package, non-editable. pip ignores setup.cfg's install_scripts, so the console
#    scripts are also linked where `ros2 run oval_ros <exe>` looks: <prefix>/lib/oval_ros/.
pkg_hash=$(hash_of setup.py setup.cfg package.xml $(find oval_ros sim_bridge config launch resource \
  -type f -not -name '*.pyc' | sort) <(echo "$if_hash"))
if ! stage_done package "$pkg_hash"; then
  echo "setup: installing oval_ros"
  # setuptools builds in build/lib and never deletes there: a moved or removed module would
  # stay installed.
  rm -rf "$build/pip" "$build/lib" "$build"/bdist.*
  "$venv/bin/pip" install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
    --force-reinstall .
  rm -rf "$root"/*.egg-info
  mkdir -p "$venv/lib/oval_ros"
  for exe in $("$venv/bin/python" -c "from importlib.metadata import distribution as d
print(' '.join(e.name for e in d('oval_ros').entry_points if e.group == 'console_scripts'))"); do
    ln -sf "$venv/bin/$exe" "$venv/lib/oval_ros/$exe"
  done
  mark_done package "$pkg_hash"
fi
echo "setup: ready ($venv). Use: source scripts/env.sh"
