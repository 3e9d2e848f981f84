#!/usr/bin/env bash
# Installs Tendon into PREFIX the way a colcon install space looks, so it runs without the checkout:
#
#   scripts/install.sh PREFIX [--no-build] [--bin-dir DIR] [--python auto|yes|no]
#   . PREFIX/setup.sh && tendon launch PREFIX/share/tendon/launch-configs/default.yaml
#
#   PREFIX/bin/                    every workspace binary (tendon, the nodes, bag_recorder, ...)
#   PREFIX/share/tendon/           launch-configs/, models/ (sim-plant/models), sweep-tables/
#                                  (laws/stiffness-schedule/data), examples/ (rclpy scripts experiments run)
#   PREFIX/share/tendon_msgs/msg/  the .msg files (+ package.xml, ament index entry)
#   PREFIX/lib/python3.11/site-packages/tendon_msgs   with --python (rclpy messages, built by CMake/rosidl
#                                  with the venv's ROS 2 wheels, as scripts/setup-venv.sh does)
#   PREFIX/setup.sh                PATH, AMENT_PREFIX_PATH (and PYTHONPATH, LD_LIBRARY_PATH with --python)
#
# The binaries find share/tendon beside themselves (<exe dir>/../share/tendon, crate tendon-share), so the
# prefix may be moved. --no-build copies what is already built (default: cargo build --release --workspace
# --bins first). --bin-dir takes the binaries from DIR instead of ${CARGO_TARGET_DIR:-target}/release.
# --python auto (default) builds the rclpy package when a venv with the ROS 2 wheels exists
# (TENDON_VENV, default <repo>/.venv). Opens no DDS participant.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
log() { printf '[install] %s\n' "$*" >&2; }
die() { log "error: $*"; exit 2; }

PREFIX="" BUILD=1 BIN_DIR="" PYTHON=auto
while (($#)); do
  case $1 in
    --no-build) BUILD=0 ;;
    --bin-dir) BIN_DIR=${2:?--bin-dir needs a folder}; shift ;;
    --python) PYTHON=${2:?--python needs auto, yes or no}; shift ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    -*) die "unknown option $1" ;;
    *) [[ -z $PREFIX ]] || die "one PREFIX only (got $PREFIX and $1)"; PREFIX=$1 ;;
  esac
  shift
done
[[ -n $PREFIX ]] || die "usage: scripts/install.sh PREFIX [--no-build] [--bin-dir DIR] [--python auto|yes|no]"
[[ $PYTHON == auto || $PYTHON == yes || $PYTHON == no ]] || die "--python must be auto, yes or no"
mkdir -p "$PREFIX"
PREFIX=$(cd "$PREFIX" && pwd)
case $PREFIX/ in "$ROOT"/*) log "note: PREFIX is inside the checkout ($ROOT)";; esac

# --- binaries ---------------------------------------------------------------------------------------
# Every [[bin]] of the workspace except the test harness's own tools (crate tendon-tests).
cd "$ROOT"
if ((BUILD)); then
  log "cargo build --release --workspace --bins"
  cargo build --release --workspace --bins
fi
[[ -n $BIN_DIR ]] || BIN_DIR=${CARGO_TARGET_DIR:-$ROOT/target}/release
mapfile -t BINS < <(cargo metadata --format-version 1 --no-deps --offline 2>/dev/null | python3 -c '
import json, sys
m = json.load(sys.stdin)
for p in m["packages"]:
    if p["name"] == "tendon-tests":
        continue
    for t in p["targets"]:
        if "bin" in t["kind"]:
            print(t["name"])
')
((${#BINS[@]})) || die "cargo metadata listed no binaries"
mkdir -p "$PREFIX/bin"
for b in "${BINS[@]}"; do
  [[ -x $BIN_DIR/$b ]] || die "$BIN_DIR/$b is missing (build first, or drop --no-build)"
  install -m 755 "$BIN_DIR/$b" "$PREFIX/bin/$b"
done
log "${#BINS[@]} binaries -> $PREFIX/bin"

# --- share data (layout: tools/share/src/lib.rs, Data::install_path) ----------------------------------
SHARE=$PREFIX/share/tendon
copy_dir() { # SRC DEST GLOB...: the matching files of SRC (not recursive) into DEST, replacing DEST
  local src=$1 dest=$2; shift 2
  rm -rf "$dest"; mkdir -p "$dest"
  local n=0 g f
  for g in "$@"; do
    for f in "$src"/$g; do
      [[ -f $f ]] || continue
      install -m 644 "$f" "$dest/"; n=$((n + 1))
    done
  done
  ((n)) || die "no $* in $src"
  log "$n files -> ${dest#"$PREFIX"/}"
}
copy_dir "$ROOT/launch-configs" "$SHARE/launch-configs" '*.yaml'
copy_dir "$ROOT/sim-plant/models" "$SHARE/models" '*.yaml'
copy_dir "$ROOT/laws/stiffness-schedule/data" "$SHARE/sweep-tables" '*.json'
copy_dir "$ROOT/examples/rclpy" "$SHARE/examples/rclpy" '*.py'
copy_dir "$ROOT/msgs/msg" "$PREFIX/share/tendon_msgs/msg" '*.msg'
install -m 644 "$ROOT/msgs/package.xml" "$PREFIX/share/tendon_msgs/package.xml"
# The ament resource index marks a package as installed in this prefix (ros2 pkg list, ament_index_python).
mkdir -p "$PREFIX/share/ament_index/resource_index/packages"
: > "$PREFIX/share/ament_index/resource_index/packages/tendon_msgs"

# --- tendon_msgs for rclpy (optional) ----------------------------------------------------------------
VENV=${TENDON_VENV:-$ROOT/.venv}
PY_SITE=""
if [[ $PYTHON != no ]]; then
  if [[ -x $VENV/bin/python3 ]] && "$VENV/bin/python3" -c 'import rclpy, rosidl_generator_py' >/dev/null 2>&1; then
    VPY=$VENV/bin/python3
    BUILD_DIR=$(mktemp -d /tmp/tendon-install-msgs.XXXXXX)
    trap 'rm -rf "$BUILD_DIR"' EXIT
    log "building tendon_msgs for rclpy with $VENV (log: $BUILD_DIR)"
    (
      export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV LD_LIBRARY_PATH=$VENV/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
      export PATH=$VENV/bin:$PATH _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
      cmake -S "$ROOT/msgs" -B "$BUILD_DIR" -DCMAKE_INSTALL_PREFIX="$PREFIX" -DPython3_EXECUTABLE="$VPY" \
        -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release > "$BUILD_DIR/configure.log" 2>&1 \
        || { tail -30 "$BUILD_DIR/configure.log" >&2; exit 1; }
      cmake --build "$BUILD_DIR" -j "$(nproc)" > "$BUILD_DIR/build.log" 2>&1 || { tail -30 "$BUILD_DIR/build.log" >&2; exit 1; }
      cmake --install "$BUILD_DIR" > "$BUILD_DIR/install.log" 2>&1 || { tail -20 "$BUILD_DIR/install.log" >&2; exit 1; }
    ) || die "tendon_msgs (rclpy) build failed"
    PY_SITE=$(cd "$PREFIX" && ls -d lib/python3*/site-packages 2>/dev/null | head -1)
    [[ -n $PY_SITE && -d $PREFIX/$PY_SITE/tendon_msgs ]] || die "the CMake install left no tendon_msgs Python package in $PREFIX/lib"
    log "tendon_msgs (rclpy) -> $PY_SITE"
  elif [[ $PYTHON == yes ]]; then
    die "--python yes needs a venv with the ROS 2 wheels at $VENV (scripts/setup-venv.sh, or set TENDON_VENV)"
  else
    log "no ROS 2 venv at $VENV: tendon_msgs for rclpy not built (--python yes to require it)"
  fi
fi

# --- setup.sh ------------------------------------------------------------------------------------------
# Finds its own folder when sourced from bash or zsh, so a moved prefix keeps working; other shells use
# the install-time path unless TENDON_PREFIX is set.
cat > "$PREFIX/setup.sh" <<EOF
# Tendon install space: . $PREFIX/setup.sh
# Sets PATH and AMENT_PREFIX_PATH${PY_SITE:+ (and PYTHONPATH, LD_LIBRARY_PATH for the rclpy messages)}.
if [ -n "\${TENDON_PREFIX:-}" ]; then _tendon_prefix=\$TENDON_PREFIX
elif [ -n "\${BASH_SOURCE:-}" ]; then _tendon_prefix=\$(cd "\$(dirname "\${BASH_SOURCE[0]}")" && pwd)
elif [ -n "\${ZSH_VERSION:-}" ]; then _tendon_prefix=\$(cd "\$(dirname "\${(%):-%x}")" && pwd)
else _tendon_prefix="$PREFIX"
fi
export PATH="\$_tendon_prefix/bin\${PATH:+:\$PATH}"
export AMENT_PREFIX_PATH="\$_tendon_prefix\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}"
EOF
if [[ -n $PY_SITE ]]; then
  cat >> "$PREFIX/setup.sh" <<EOF
export PYTHONPATH="\$_tendon_prefix/$PY_SITE\${PYTHONPATH:+:\$PYTHONPATH}"
export LD_LIBRARY_PATH="\$_tendon_prefix/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
EOF
fi
echo 'unset _tendon_prefix' >> "$PREFIX/setup.sh"
log "done: . $PREFIX/setup.sh"
