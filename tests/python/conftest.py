"""Fixtures for the rclpy tests: repo paths and running commands inside a fresh private network
namespace (scripts/in-netns.sh: only lo, multicast routed to it, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).

Anything that calls rclpy.init() must run through `in_netns` (the project's network rule); the
pytest process itself only imports and serialises.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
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


class Namespace:
    """One private network namespace for a whole test (the project's network rule).

    A holder process started through scripts/in-netns.sh keeps the namespace alive; every command
    of the test (the Tendon stack, `tendon` tools, rclpy scripts) joins it with `nsenter --net`, so
    they all discover each other and nothing else. Output goes to files in `log_dir`; `close()`
    stops what it started (SIGINT to each process group, then SIGKILL) and the holder.
    """

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self.holder = subprocess.Popen(
            ["bash", str(IN_NETNS), "sh", "-c", "echo inside; exec sleep 3600"],
            stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
        )
        line = self.holder.stdout.readline()  # in-netns.sh prints only after unshare + lo setup
        if line.strip() != "inside":
            self.holder.kill()
            pytest.fail(f"namespace holder did not start: {line!r}")
        self.net = f"/proc/{self.holder.pid}/ns/net"
        if os.readlink(self.net) == os.readlink("/proc/self/ns/net"):
            self.holder.kill()
            pytest.fail("holder is not in a private network namespace")
        venv_bin = Path(sys.executable).parent
        self.env = dict(os.environ)
        self.env.update(
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            TENDON_ONLY_LOOPBACK="1",
            PYTHONUNBUFFERED="1",
            PATH=f"{venv_bin}:{os.environ.get('PATH', '')}",
            VIRTUAL_ENV=str(venv_bin.parent),
        )

    def _cmd(self, cmd) -> list[str]:
        return ["nsenter", f"--net={self.net}", "--", *map(str, cmd)]

    def popen(self, name: str, cmd, **kw) -> subprocess.Popen:
        """Starts `cmd` inside; stdout/stderr go to <log_dir>/<name>.out/.err."""
        out = open(self.log_dir / f"{name}.out", "w")
        err = open(self.log_dir / f"{name}.err", "w")
        p = subprocess.Popen(self._cmd(cmd), stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                             env=self.env, cwd=REPO_ROOT, start_new_session=True, **kw)
        self.procs.append((name, p))
        return p

    def run(self, cmd, timeout: float = 60.0, check: bool = True) -> subprocess.CompletedProcess:
        """Runs `cmd` inside to completion."""
        try:
            res = subprocess.run(self._cmd(cmd), capture_output=True, text=True, timeout=timeout,
                                 stdin=subprocess.DEVNULL, env=self.env, cwd=REPO_ROOT)
        except subprocess.TimeoutExpired as e:
            pytest.fail(f"timed out after {timeout} s: {cmd}\n--- stdout ---\n{e.stdout}\n--- stderr ---\n{e.stderr}\n{self.tails()}")
        if check and res.returncode != 0:
            pytest.fail(f"exit {res.returncode}: {cmd}\n--- stdout ---\n{res.stdout[-3000:]}\n--- stderr ---\n{res.stderr[-3000:]}\n{self.tails()}")
        return res

    def output(self, name: str) -> str:
        return (self.log_dir / f"{name}.out").read_text()

    def wait(self, name: str, p: subprocess.Popen, timeout: float, ok_codes=(0,)) -> str:
        """Waits for a process started with popen to exit (successfully); returns its stdout."""
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{name} still running after {timeout} s\n{self.tails()}")
        if rc not in ok_codes:
            pytest.fail(f"{name} exited {rc}\n{self.tails()}")
        return self.output(name)

    def wait_for_output(self, name: str, text: str, timeout: float) -> str:
        """Waits until <name>.out contains `text`."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            out = self.output(name)
            if text in out:
                return out
            time.sleep(0.05)
        pytest.fail(f"'{text}' not in {name}'s output after {timeout} s\n{self.tails()}")

    def tails(self, n: int = 25) -> str:
        parts = []
        for name, _ in self.procs:
            for ext in ("out", "err"):
                f = self.log_dir / f"{name}.{ext}"
                if f.exists():
                    lines = f.read_text(errors="replace").splitlines()[-n:]
                    parts.append(f"--- {name}.{ext} ---\n" + "\n".join(lines))
        return "\n".join(parts)

    def stop(self, p: subprocess.Popen, grace: float = 8.0) -> None:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
                p.wait(timeout=grace)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait(timeout=5)

    def close(self) -> None:
        for _, p in reversed(self.procs):
            self.stop(p)
        self.holder.kill()
        self.holder.wait(timeout=5)


@pytest.fixture
def netns(tmp_path) -> Namespace:
    """A private network namespace shared by everything one test starts."""
    ns = Namespace(tmp_path)
    try:
        yield ns
    finally:
        ns.close()


@pytest.fixture(scope="session")
def tendon_bin(release_bin_dir) -> Path:
    """The release `tendon` binary (scripts/test.sh builds it)."""
    p = release_bin_dir / "tendon"
    if not p.is_file():
        pytest.fail(f"{p} missing: cargo build --release --workspace --bins")
    return p
