#!/usr/bin/env bash
# Create or update the project's virtual environment: idempotent, no system-wide paths.
#   1. .venv (python3 -m venv, without pip: pip comes pinned from requirements.txt) on first use;
#   2. the installer: uv, pinned in requirements.txt, put into the venv by the system python's pip.
#      If that fails (or LINGP_INSTALLER=pip), the venv gets pip from ensurepip and pip installs
#      everything instead: the same pins, more slowly (README);
#   3. the pinned Python dependencies of requirements.txt (ROS 2 Jazzy wheels included);
#   4. the interface package msg_defs/ built with CMake and Ninja (a unity build:
#      tools/msg_defs_unity.cmake) and installed into the venv prefix, then Crazyswarm2's
#      interface packages (msg_defs/crazyswarm2/) where Python does not import them already;
#   5. this package installed editable, plus its ament-index/lib layout for `ros2 run`, and
#      AMENT_PREFIX_PATH set by bin/activate so a real ros2cli finds it;
# Steps 3 and 4 overlap: the ROS wheels (what the msg build needs) are installed first, then the
# rest of requirements.txt is installed while msg_defs/ builds in the background.
# Each step is skipped when the inputs it depends on have not changed since it last ran
# (a hash of those inputs is kept in .venv/.stamp-<step>).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=${LINGP_VENV:-$root/.venv}
python=${PYTHON:-python3}
cd "$root"

say() { printf '[setup %3d s] %s\n' "$SECONDS" "$*"; }

logs="$root/build"
mkdir -p "$logs"

fingerprint() { cat "$@" | sha256sum | cut -d' ' -f1; }

up_to_date() {  # up_to_date STEP HASH
  [ -f "$venv/.stamp-$1" ] && [ "$(cat "$venv/.stamp-$1")" = "$2" ]
}

mark_done() { echo "$2" > "$venv/.stamp-$1"; }

logged() {  # logged LOG CMD...: run CMD with its output in LOG; on failure show the log's end
  local log=$1
  shift
  "$@" > "$log" 2>&1 || { say "FAILED: ${*:1:3} ... (full log: $log)"; tail -30 "$log"; return 1; }
}

if [ ! -x "$venv/bin/python" ]; then
  say "creating $venv"
  "$python" -m venv --without-pip "$venv"
fi

uv_pin=$(grep -E '^uv==' requirements.txt)
uv="$venv/bin/uv"
if [ "${LINGP_INSTALLER:-uv}" = pip ]; then
  uv=""
elif [ "$("$uv" --version 2>/dev/null | cut -d' ' -f2)" != "${uv_pin#uv==}" ]; then
  # pip's --python (pip >= 22.3) installs into the venv, so the venv itself needs no pip for this.
  "$python" -m pip --python "$venv/bin/python" install --quiet --disable-pip-version-check "$uv_pin" \
    > "$logs/uv.log" 2>&1 || { say "could not install $uv_pin ($logs/uv.log): installing with pip instead"; uv=""; }
fi
if [ -z "$uv" ] && ! "$venv/bin/python" -m pip --version > /dev/null 2>&1; then
  logged "$logs/ensurepip.log" "$venv/bin/python" -m ensurepip
fi

install() {  # install LOG PIP-ARGS...: uv pip install into the venv, or pip when there is no uv
  local log=$1
  shift
  if [ -n "$uv" ]; then
    logged "$log" "$uv" pip install --python "$venv/bin/python" "$@"
  else
    logged "$log" "$venv/bin/python" -m pip install --disable-pip-version-check "$@"
  fi
}

build_interfaces() {  # build_interfaces SRC NAME [CMAKE-ARGS...]: configure, build, install SRC into the venv
  # Ninja (from its PyPI wheel) sees the whole build graph and keeps every core busy, where the
  # Makefile generator's per-target recursion idles them: 28-39 s against 49-55 s here.
  local src=$1 name=$2
  shift 2
  local build="$root/build/$name"
  rm -rf "$build"
  logged "$logs/$name.configure.log" cmake -S "$src" -B "$build" -G Ninja \
    -DCMAKE_MAKE_PROGRAM="$venv/bin/ninja" -DCMAKE_INSTALL_PREFIX="$venv" \
    -DCMAKE_PREFIX_PATH="$venv" -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF \
    -DCMAKE_PROJECT_INCLUDE="$root/tools/msg_defs_unity.cmake" "$@" \
    && logged "$logs/$name.build.log" cmake --build "$build" -j"$(nproc)" \
    && logged "$logs/$name.install.log" cmake --install "$build"
}

# Crazyswarm2's interface packages (msg_defs/crazyswarm2/), for the crazyswarm2 interface: built
# only where Python cannot import them already, so a sourced workspace with the real Crazyswarm2
# keeps its own. A stamp means we built it before, so an edit is rebuilt.
standins=()
for src in msg_defs/crazyswarm2/*/; do
  name=$(basename "$src")
  hash=$(fingerprint $(find "$src" -type f | sort) requirements.txt tools/msg_defs_unity.cmake msg_defs/cmake/drop_manylinux_includes.cmake)
  if up_to_date "$name" "$hash"; then
    continue
  elif [ ! -f "$venv/.stamp-$name" ] && "$venv/bin/python" -c "import $name.msg" 2> /dev/null; then
    say "$name is importable already (a Crazyswarm2 workspace?): not building our stand-in"
  else
    standins+=("$name:$hash")
  fi
done

build_msgs() {
  if ! up_to_date msgs "$msgs_hash"; then
    build_interfaces msg_defs msg_defs || return 1
  fi
  local entry
  for entry in "${standins[@]}"; do
    build_interfaces "msg_defs/crazyswarm2/${entry%%:*}" "${entry%%:*}" \
      -DCMAKE_PROJECT_TOP_LEVEL_INCLUDES="$root/msg_defs/cmake/drop_manylinux_includes.cmake" || return 1
    mark_done "${entry%%:*}" "${entry#*:}"
  done
}

req_hash=$(fingerprint requirements.txt)
msgs_hash=$(fingerprint $(find msg_defs -path msg_defs/crazyswarm2 -prune -o -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.txt' -o -name '*.cmake' -o -name '*.xml' \) -print | sort) requirements.txt tools/msg_defs_unity.cmake)
msgs_pid=""
if ! up_to_date msgs "$msgs_hash" || [ ${#standins[@]} -gt 0 ]; then
  if ! up_to_date requirements "$req_hash"; then
    # The msg build needs the ROS wheels, catkin-pkg and ninja; their own dependencies come
    # along, held to requirements.txt's pins by -c.
    say "installing the ROS 2 wheels (what msg_defs/ needs to build)"
    install "$logs/pip-ros.log" -c requirements.txt $(grep -E '^(ros-[a-z0-9-]+|catkin-pkg|ninja)==' requirements.txt)
  fi
  say "building msg_defs/ (lingp_mpc_msgs${standins:+ and the stand-ins ${standins[*]%%:*}}) into $venv, in the background"
  build_msgs &
  msgs_pid=$!
fi

if ! up_to_date requirements "$req_hash"; then
  say "installing pinned dependencies (requirements.txt)"
  install "$logs/pip.log" -r requirements.txt || { [ -z "$msgs_pid" ] || wait "$msgs_pid" || true; exit 1; }
  mark_done requirements "$req_hash"
fi

if [ -n "$msgs_pid" ]; then
  say "waiting for the msg_defs/ build"
  wait "$msgs_pid" || exit 1
  say "msg_defs/ built and installed"
  mark_done msgs "$msgs_hash"
fi

hash=$(fingerprint setup.py setup.cfg package.xml requirements.txt $(find launch params -name '*.launch.py' -o -name '*.yaml' 2>/dev/null | sort))
if ! up_to_date package "$hash"; then
  say "installing lingp_mpc_ros (editable) and its ros2-run layout"
  install "$logs/pip-editable.log" --no-deps --no-build-isolation -e .
  # Editable wheels leave data_files out; install_data puts the ament index marker,
  # share/lingp_mpc_ros/package.xml and lib/lingp_mpc_ros/<exe> into the venv prefix.
  "$venv/bin/python" -W ignore setup.py --quiet install_data --install-dir "$venv" > /dev/null
  mark_done package "$hash"
fi

# A real ros2cli (`ros2 run`, `ros2 pkg`) finds packages through the ament index of the prefixes
# in AMENT_PREFIX_PATH; the venv is one such prefix (step 5), so bin/activate puts it in front and
# deactivate restores the previous value. The block is replaced, not appended, on every run.
activate="$venv/bin/activate"
sed -i '/^# >>> lingp_mpc_ros ament prefix/,/^# <<< lingp_mpc_ros ament prefix/d' "$activate"
cat >> "$activate" <<'ACTIVATE'
# >>> lingp_mpc_ros ament prefix (tools/setup_env.sh)
_lingp_old_ament_prefix_path=${AMENT_PREFIX_PATH-__unset__}
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
eval "_lingp_venv_$(declare -f deactivate)"
deactivate () {
    if [ "$_lingp_old_ament_prefix_path" = __unset__ ]; then
        unset AMENT_PREFIX_PATH
    else
        export AMENT_PREFIX_PATH="$_lingp_old_ament_prefix_path"
    fi
    unset _lingp_old_ament_prefix_path
    _lingp_venv_deactivate "$@"
    unset -f _lingp_venv_deactivate
}
# <<< lingp_mpc_ros ament prefix
ACTIVATE

say "environment ready in $venv"
