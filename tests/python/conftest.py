"""Fixtures for the rclpy tests: repo paths and running commands inside a fresh private network
namespace (scripts/in-netns.sh: only lo, multicast routed to it, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).

Anything that calls rclpy.init() must run through `in_netns` (the project's network rule); the
pytest process itself only imports and serialises.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
IN_NETNS = REPO_ROOT / "scripts" / "in-netns.sh"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def release_bin_dir() -> Path:
    """target/release (or $CARGO_TARGET_DIR/release), where scripts/test.sh built the binaries."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO_ROOT / "target"))
    if not target.is_absolute():
        target = REPO_ROOT / target
    return target / "release"


@pytest.fixture(scope="session")
def python_exe() -> str:
    """The interpreter running pytest (the venv's, with rclpy and tendon_msgs)."""
    return sys.executable


class NetnsRunner:
    """Runs a command to completion in a fresh private network namespace, with a timeout."""

    def __call__(self, cmd: list[str], timeout: float = 60.0, check: bool = True, **kw) -> subprocess.CompletedProcess:
        full = ["bash", str(IN_NETNS), *map(str, cmd)]
        try:
            res = subprocess.run(full, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL, **kw)
        except subprocess.TimeoutExpired as e:
            pytest.fail(f"timed out after {timeout} s: {cmd}\n--- stdout ---\n{e.stdout}\n--- stderr ---\n{e.stderr}")
        if check and res.returncode != 0:
            pytest.fail(f"exit {res.returncode}: {cmd}\n--- stdout ---\n{res.stdout[-4000:]}\n--- stderr ---\n{res.stderr[-4000:]}")
        return res


@pytest.fixture
def in_netns() -> NetnsRunner:
    return NetnsRunner()
