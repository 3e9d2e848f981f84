#!/usr/bin/env python3
"""Command a running Tendon SEA loop from plain rclpy, and watch it follow.

What it does, in order:
  1. publishes one tendon_msgs/msg/StiffnessCommand on <ns>/stiffness_command (an impedance request;
     the SEA force loop ignores it today, other nodes and `tendon topic echo` can read it);
  2. publishes a tendon_msgs/msg/ForceCommand (a constant force set-point) on <ns>/force_command;
  3. watches <ns>/command until the controller's force_reference_n switches to that force, then
     watches <ns>/state until --settle-s of *simulated* time has passed (header stamps, so this works
     the same in lockstep, where the plant runs faster than real time, and in real time);
  4. prints one JSON line: when the switch happened, the mean force over the last --window-s and its
     error in percent of the command.

Run it next to the stack, inside the same private network namespace (the project's network rule):

    scripts/in-netns.sh sh -c 'target/release/tendon launch launch-configs/default.yaml \
        sim_duration_s:=0 record:=false & sleep 3; python3 examples/rclpy/command_loop.py --force-n 60'

Needs rclpy and the tendon_msgs Python package (scripts/setup-venv.sh builds both into .venv).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from tendon_msgs.msg import ForceCommand, SeaCommand, SeaState, StiffnessCommand


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--namespace", default="/sea", help="namespace of the SEA nodes (default /sea)")
    ap.add_argument("--joint", default="knee")
    ap.add_argument("--force-n", type=float, default=60.0, help="force set-point to command, N")
    ap.add_argument("--stiffness-n-per-m", type=float, default=1500.0, help="K* of the StiffnessCommand, N/m")
    ap.add_argument("--damping-n-s-per-m", type=float, default=12.5, help="B* of the StiffnessCommand, N s/m")
    ap.add_argument("--setpoint-m", type=float, default=0.02, help="x2* of the StiffnessCommand, m")
    ap.add_argument("--ramp-time-s", type=float, default=0.25, help="ramp of the StiffnessCommand, s")
    ap.add_argument("--settle-s", type=float, default=3.0, help="simulated time to watch after the switch, s")
    ap.add_argument("--window-s", type=float, default=1.0, help="the last part of --settle-s that is averaged, s")
    ap.add_argument("--wait-subscribers", type=int, default=1,
                    help="wait for this many subscribers of the stiffness topic before sending it (0: don't)")
    ap.add_argument("--timeout-s", type=float, default=60.0, help="give up after this much wall time, s")
    a = ap.parse_args()
    ns = a.namespace.rstrip("/")

    rclpy.init()
    node = Node("command_loop")
    # Commands: rclpy's default QoS (reliable, volatile, keep-last 10) matches Tendon's command QoS.
    stiff_pub = node.create_publisher(StiffnessCommand, f"{ns}/stiffness_command", 10)
    force_pub = node.create_publisher(ForceCommand, f"{ns}/force_command", 10)
    # State and command: best-effort, keep-last 1. A best-effort reader matches both the lockstep
    # (reliable) and the real-time (best-effort) writers, and it never holds the plant back; keep-last 1
    # lets Python skip samples it cannot keep up with (the lockstep plant runs several times real time).
    # The state reader keeps a few more (depth 50) so the averaging window has enough samples.
    watch = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
    watch_state = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
    latest = {"cmd": None}
    node.create_subscription(SeaCommand, f"{ns}/command", lambda m: latest.__setitem__("cmd", m), watch)
    states: list[tuple[float, float]] = []
    node.create_subscription(SeaState, f"{ns}/state", lambda m: states.append((stamp_s(m), m.force_n)), watch_state)

    deadline = time.monotonic() + a.timeout_s

    def spin_until(cond) -> bool:
        while not cond():
            if time.monotonic() > deadline:
                return False
            rclpy.spin_once(node, timeout_sec=0.02)
        return True

    def fail(why: str) -> int:
        print(json.dumps({"ok": False, "error": why}), flush=True)
        node.destroy_node()
        rclpy.shutdown()
        return 1

    # 1. The stiffness request. A short-lived publisher waits for its reader (NOTES pitfall 3: the
    # reader also has to match the writer, hence the extra half second).
    if a.wait_subscribers > 0:
        if not spin_until(lambda: stiff_pub.get_subscription_count() >= a.wait_subscribers):
            return fail(f"no subscriber on {ns}/stiffness_command")
        t = time.monotonic()
        spin_until(lambda: time.monotonic() - t > 0.5)
    stiff = StiffnessCommand(joint=a.joint, stiffness_n_per_m=a.stiffness_n_per_m,
                             damping_n_s_per_m=a.damping_n_s_per_m, setpoint_m=a.setpoint_m,
                             ramp_time_s=a.ramp_time_s)
    stiff.header.stamp = node.get_clock().now().to_msg()
    stiff.header.frame_id = a.joint
    stiff_pub.publish(stiff)

    # 2. The force set-point, once the controller reads it.
    if not spin_until(lambda: force_pub.get_subscription_count() >= 1 and latest["cmd"] is not None):
        return fail(f"no controller on {ns}/force_command or no {ns}/command traffic")
    t = time.monotonic()
    spin_until(lambda: time.monotonic() - t > 0.5)
    fc = ForceCommand(joint=a.joint, force_n=a.force_n)
    fc.header.stamp = node.get_clock().now().to_msg()
    force_pub.publish(fc)

    # 3. The switch: the first command that tracks our force.
    if not spin_until(lambda: latest["cmd"] is not None and latest["cmd"].force_reference_n == a.force_n):
        return fail(f"force_reference_n never became {a.force_n}")
    t_switch = stamp_s(latest["cmd"])
    states.clear()
    if not spin_until(lambda: bool(states) and states[-1][0] >= t_switch + a.settle_s):
        return fail("the state stopped before the loop settled")
    window = [f for (ts, f) in states if ts >= t_switch + a.settle_s - a.window_s]
    mean = sum(window) / len(window)
    err_pct = 100.0 * abs(mean - a.force_n) / abs(a.force_n) if a.force_n else abs(mean)

    # 4. The outcome.
    print(json.dumps({
        "ok": True,
        "stiffness_command": {"joint": stiff.joint, "stiffness_n_per_m": stiff.stiffness_n_per_m,
                              "damping_n_s_per_m": stiff.damping_n_s_per_m, "setpoint_m": stiff.setpoint_m,
                              "ramp_time_s": stiff.ramp_time_s},
        "force_command_n": a.force_n,
        "switch_stamp_s": t_switch,
        "window_samples": len(window),
        "window_mean_force_n": mean,
        "window_min_force_n": min(window),
        "window_max_force_n": max(window),
        "error_pct": err_pct,
    }), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
