#!/usr/bin/env bash
# Runs a command inside a fresh private network namespace that has only loopback (up, multicast on,
# 224.0.0.0/4 routed to lo), so DDS discovery can never leave the machine (the project's network rule).
#
#   scripts/in-netns.sh <cmd> [args...]        e.g. scripts/in-netns.sh python3 my_rclpy_check.py
#
# Sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (rclpy) and TENDON_ONLY_LOOPBACK=1 (Tendon's RustDDS
# participants), and puts <repo>/.venv/bin first on PATH when that venv exists (TENDON_NO_VENV=1 skips it).
# The namespace disappears when the command and everything it started exit. Needs root (unshare -n).
set -euo pipefail
if (($# == 0)); then
  echo "usage: $0 <cmd> [args...]" >&2
  exit 2
fi
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [[ -z ${TENDON_NO_VENV:-} && -x $ROOT/.venv/bin/python3 ]]; then
  export PATH=$ROOT/.venv/bin:$PATH VIRTUAL_ENV=$ROOT/.venv
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST TENDON_ONLY_LOOPBACK=1
exec unshare -n -- sh -c '
  set -e
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
  exec "$@"' in-netns "$@"
