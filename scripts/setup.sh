#!/usr/bin/env bash
# One-command environment for affordance_ros. Idempotent; a second run takes a few seconds.
#
#   scripts/setup.sh            # .venv/ + pinned PyPI deps + colcon build into install/ + env.sh
#   scripts/setup.sh --cluster  # + the Ray backend of the batch explorations (requirements-cluster.txt)
#   source scripts/env.sh       # in any new shell afterwards
#
# Two ways ROS 2 Jazzy comes in:
#   * PyPI wheels (default, no ROS on the machine): ros-jazzy-* wheels install into .venv/;
#     the wheels' cmake exports name include paths of the machine that built them, which we
#     rewrite inside .venv/ (nothing outside the checkout is touched).
#   * A real ROS Jazzy install (/opt/ros/jazzy, or AFFORDANCE_ROS_SETUP=/path/to/setup.bash):
#     .venv/ is created with --system-site-packages and only the non-ROS deps are installed.
# Everything is written inside the checkout: .venv/, build/, install/, log/, scripts/env.sh.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
CLUSTER=0
for arg in "$@"; do
  case "$arg" in
    --cluster) CLUSTER=1 ;;
    *) echo "usage: scripts/setup.sh [--cluster]" >&2; exit 2 ;;
  esac
done
VENV="$ROOT/.venv"
PYTHON=${PYTHON:-python3}
ROS_SETUP=${AFFORDANCE_ROS_SETUP:-/opt/ros/jazzy/setup.bash}
t0=$(date +%s)
log() { printf '[setup %3ss] %s\n' "$(($(date +%s) - t0))" "$*"; }
mkdir -p "$ROOT/log"
# Long steps (pip, colcon) show their progress as it happens: every line goes to the step's
# log file, the progress lines to the console, and a step that prints nothing for 6 s gets a
# "still running" line, so the console never goes quiet for long.
STAMP=$(mktemp)
trap 'rm -f "$STAMP"' EXIT
show() {  # show PREFIX REGEX LOGFILE < lines: all to LOGFILE, the matching ones to the console
  local prefix=$1 pattern=$2 file=$3 line
  : > "$file"
  while IFS= read -r line; do
    printf '%s\n' "$line" >> "$file"
    if [[ $line =~ $pattern ]]; then log "$prefix: ${line:0:150}"; touch "$STAMP"; fi
  done
}
heartbeat() {  # heartbeat WHAT: a line whenever the console was quiet for 6 s
  local start nap=
  start=$(date +%s)
  trap '[ -n "$nap" ] && kill "$nap" 2>/dev/null; exit 0' TERM
  while :; do
    sleep 2 & nap=$!
    wait "$nap"
    if [ $(($(date +%s) - $(stat -c %Y "$STAMP"))) -ge 6 ]; then
      log "$1: still running ($(($(date +%s) - start)) s)"
      touch "$STAMP"
    fi
  done
}
step() {  # step WHAT PATTERN LOGFILE CMD...: CMD's output through show, with a heartbeat
  local what=$1 pattern=$2 file=$3 hb rc=0
  shift 3
  touch "$STAMP"
  heartbeat "$what" &
  hb=$!
  "$@" 2>&1 | show "$what" "$pattern" "$file" || rc=$?
  kill "$hb" 2>/dev/null
  wait "$hb" 2>/dev/null || true
  return "$rc"
}
PIP_PROGRESS='^(Collecting|Downloading|Installing collected|Successfully installed|ERROR|error)'
UV_PROGRESS='^(Resolved|Prepared|Installed|Uninstalled|Audited|error|warning)'
# uv (from PyPI) installs the ~250 pinned wheels in seconds where pip takes over a minute
# (mostly unpacking the ROS wheels); pip is the fallback when uv cannot be installed or fails,
# and AFFORDANCE_INSTALLER=pip always uses it (e.g. behind a mirror only pip.conf names: uv
# reads UV_INDEX_URL / UV_EXTRA_INDEX_URL instead).
UV_VERSION=0.13.8
INSTALLER=${AFFORDANCE_INSTALLER:-uv}
install_requirements() {  # install_requirements LOGFILE -r FILE...
  local file=$1
  shift
  if [ "$INSTALLER" = uv ] && [ ! -x "$VENV/bin/uv" ]; then
    "$VENV/bin/python" -m pip install --disable-pip-version-check -q "uv==$UV_VERSION" \
      >> "$ROOT/log/setup-uv.txt" 2>&1 || { log "uv did not install; using pip"; INSTALLER=pip; }
  fi
  if [ "$INSTALLER" = uv ]; then
    step uv "$UV_PROGRESS" "$file" "$VENV/bin/uv" pip install --compile-bytecode \
      --python "$VENV/bin/python" \
      "$@" && return 0
    log "uv pip install failed ($file); trying pip"
  fi
  step pip "$PIP_PROGRESS" "$file" \
    "$VENV/bin/python" -m pip install --disable-pip-version-check --progress-bar off "$@"
}

if [ -f "$ROS_SETUP" ]; then
  MODE=system-ros
  set +u
  # shellcheck disable=SC1090
  source "$ROS_SETUP"
  set -u
else
  MODE=pypi-ros
fi
log "mode: $MODE"

# --- 1. virtual environment + pinned dependencies (skipped when the pins did not change) ---
if [ ! -x "$VENV/bin/python" ]; then
  log "creating $VENV"
  if [ "$MODE" = system-ros ]; then
    "$PYTHON" -m venv --system-site-packages "$VENV"
  else
    "$PYTHON" -m venv "$VENV"
  fi
fi
REQS=(requirements-base.txt)
[ "$MODE" = pypi-ros ] && REQS+=(requirements.txt)
want=$(cat "${REQS[@]}" | sha256sum | cut -d' ' -f1)
have=$(cat "$VENV/.affordance-requirements.sha256" 2>/dev/null || true)
if [ "$want" != "$have" ]; then
  log "installing pinned dependencies (${REQS[*]})"
  req_args=()
  for r in "${REQS[@]}"; do req_args+=(-r "$r"); done
  install_requirements "$ROOT/log/setup-pip.txt" "${req_args[@]}" \
    || { log "installing the dependencies FAILED (log/setup-pip.txt)"; exit 1; }
  "$VENV/bin/python" -m pip check >/dev/null 2>&1 || log "warning: pip check reports conflicts"
  echo "$want" > "$VENV/.affordance-requirements.sha256"
else
  log "dependencies up to date"
fi

# the optional Ray extra, tracked apart so runs with and without --cluster do not reinstall
if [ "$CLUSTER" = 1 ]; then
  want=$(sha256sum requirements-cluster.txt | cut -d' ' -f1)
  have=$(cat "$VENV/.affordance-cluster.sha256" 2>/dev/null || true)
  if [ "$want" != "$have" ]; then
    log "installing the cluster extra (requirements-cluster.txt)"
    install_requirements "$ROOT/log/setup-pip-cluster.txt" -r requirements-cluster.txt \
      || { log "installing the cluster extra FAILED (log/setup-pip-cluster.txt)"; exit 1; }
    "$VENV/bin/python" -c "import ray" || { log "error: Ray did not install"; exit 1; }
    echo "$want" > "$VENV/.affordance-cluster.sha256"
  else
    log "cluster extra up to date"
  fi
fi

PY_INCLUDE=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['include'])")
NUMPY_INCLUDE=$("$VENV/bin/python" -c "import numpy; print(numpy.get_include())")

# --- 2. map the wheels' build-machine include paths onto this interpreter (inside .venv) ---
if [ "$MODE" = pypi-ros ]; then
  mapfile -t exports < <(grep -l "/opt/python/cp" "$VENV"/share/*/cmake/export_*__rosidl_generator_pyExport.cmake 2>/dev/null || true)
  if [ "${#exports[@]}" -gt 0 ]; then
    log "rewriting Python include dirs in ${#exports[@]} rosidl cmake exports"
    sed -i -E "s#INTERFACE_INCLUDE_DIRECTORIES \"/opt/python/cp[^\"]*\"#INTERFACE_INCLUDE_DIRECTORIES \"${PY_INCLUDE};${NUMPY_INCLUDE}\"#" "${exports[@]}"
  fi
  export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
fi

# --- 3. colcon build: interfaces (ament_cmake) + the Python package (ament_python) ---
export PATH="$VENV/bin:$PATH"
export VIRTUAL_ENV="$VENV"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
export LD_LIBRARY_PATH="$VENV/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
log "colcon build"
# colcon runs make with -j<cores> -l<cores>: while the load average is above the core count
# (right after another job on a 2-core machine) -l holds make to one job, which doubled the
# interface build here (47 s -> 84-96 s). Jobs by count only, unless the caller says otherwise.
export MAKEFLAGS="${MAKEFLAGS:--j$(nproc 2>/dev/null || echo 2)}"
# console_direct: cmake's and make's own lines ("[ 40%] Building C object ..."), shown as
# they come; everything goes to log/setup-colcon.txt
step colcon '^(Starting >>>|Finished <<<|Failed|Summary:|\[ *[0-9]+%\]|CMake Error)' \
  "$ROOT/log/setup-colcon.txt" \
  "$VENV/bin/colcon" --log-base "$ROOT/log" build \
  --base-paths "$ROOT" "$ROOT/affordance_interfaces" \
  --build-base "$ROOT/build" --install-base "$ROOT/install" \
  --symlink-install --event-handlers console_direct+ console_start_end+ console_cohesion- \
  status- summary+ \
  --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
  || { tail -40 "$ROOT/log/setup-colcon.txt"; exit 1; }

# --- 4. scripts/env.sh: everything a new shell needs (venv, ROS, this workspace) ---
cat > "$ROOT/scripts/env.sh" <<EOF
# Generated by scripts/setup.sh ($MODE) — source it: \`source scripts/env.sh\`
_aff_root="$ROOT"
_aff_restore_u=0; case \$- in *u*) _aff_restore_u=1; set +u;; esac
if [ "$MODE" = system-ros ]; then source "$ROS_SETUP"; fi
export VIRTUAL_ENV="\$_aff_root/.venv"
case ":\$PATH:" in *":\$VIRTUAL_ENV/bin:"*) ;; *) export PATH="\$VIRTUAL_ENV/bin:\$PATH";; esac
if [ "$MODE" = pypi-ros ]; then
  # What the wheels' .pth bootstrapper would do by re-executing Python: do it once here.
  _aff_ld="\$VIRTUAL_ENV/lib"
  for _d in "\$VIRTUAL_ENV"/lib/python3*/site-packages/ros_*.libs; do [ -d "\$_d" ] && _aff_ld="\$_aff_ld:\$_d"; done
  case ":\${LD_LIBRARY_PATH:-}:" in *":\$VIRTUAL_ENV/lib:"*) ;; *) export LD_LIBRARY_PATH="\$_aff_ld\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}";; esac
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  case ":\${AMENT_PREFIX_PATH:-}:" in *":\$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="\$VIRTUAL_ENV\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}";; esac
  case ":\${CMAKE_PREFIX_PATH:-}:" in *":\$VIRTUAL_ENV:"*) ;; *) export CMAKE_PREFIX_PATH="\$VIRTUAL_ENV\${CMAKE_PREFIX_PATH:+:\$CMAKE_PREFIX_PATH}";; esac
  unset _aff_ld _d
fi
export RMW_IMPLEMENTATION="\${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
source "\$_aff_root/install/local_setup.bash"
# The source tree wins over colcon's build copy, so edits take effect without a rebuild.
case ":\${PYTHONPATH:-}:" in *":\$_aff_root:"*) ;; *) export PYTHONPATH="\$_aff_root\${PYTHONPATH:+:\$PYTHONPATH}";; esac
[ "\$_aff_restore_u" = 1 ] && set -u
unset _aff_root _aff_restore_u
EOF
log "wrote scripts/env.sh"

# --- 5. smoke check in a clean sub-shell, the way a user's new shell would see it ---
env -i HOME="$HOME" PATH=/usr/local/bin:/usr/bin:/bin bash -c "
  source '$ROOT/scripts/env.sh' &&
  python -c 'import rclpy, affordance_interfaces.srv, affordance_interfaces.msg, affordance_interfaces.action' &&
  test -x \"\$(python -m affordance_ros.tools.ros2run --which affordance_ros tactile_preprocessor)\"
" || { log "smoke check FAILED"; exit 1; }
log "done: source scripts/env.sh"
