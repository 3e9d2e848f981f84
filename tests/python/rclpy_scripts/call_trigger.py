"""Calls std_srvs/srv/Trigger services in order, with a pause after each: `call_trigger.py SRV[@SLEEP_S] ...`.
Prints one JSON line per call: {"service", "success", "message"}. Used by tests/tests/bags.rs to drive
`tendon bag play`'s ~/pause, ~/resume, ~/play_next from real rclpy."""
import json
import sys
import time

import rclpy
from std_srvs.srv import Trigger


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("trigger_caller")
    try:
        for arg in sys.argv[1:]:
            name, _, sleep_s = arg.partition("@")
            cli = node.create_client(Trigger, name)
            if not cli.wait_for_service(timeout_sec=20.0):
                print(json.dumps({"service": name, "error": "not available"}), flush=True)
                return 1
            # A fresh client right after wait_for_service can miss its reply (NOTES pitfall 4).
            end = time.monotonic() + 0.1
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.02)
            fut = cli.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
            r = fut.result()
            if r is None:
                print(json.dumps({"service": name, "error": "no reply"}), flush=True)
                return 1
            print(json.dumps({"service": name, "success": r.success, "message": r.message}), flush=True)
            if sleep_s:
                time.sleep(float(sleep_s))
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
