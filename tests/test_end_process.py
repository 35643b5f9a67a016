"""A node process that stopped cleanly ends without the interpreter's teardown (``spin.end_process``) and still
leaves nothing behind: its ROS context is finalised first, so Fast DDS deletes its participant and the
participant's shared-memory segments.  A bare ``os._exit`` in the same place leaves them (the control)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SHM = Path("/dev/shm")

NODE = """
import os, sys, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("end_process_probe")
pub = node.create_publisher(String, "/end_process_probe", 10)
sub = node.create_subscription(String, "/end_process_probe", lambda m: None, 10)
for _ in range(5):
    pub.publish(String(data="x"))
    rclpy.spin_once(node, timeout_sec=0.05)
if sys.argv[1] == "bare":
    os._exit(0)
node.destroy_node()
rclpy.try_shutdown()
print("flushed at the end", flush=False)
from pen_common.ros.spin import end_process
end_process(3)
"""


def _segments() -> set[str]:
    # Fast DDS's per-participant segments; the shared port files (fastrtps_port*) outlive any one process
    return {p.name for p in SHM.glob("fastrtps_*") if not p.name.startswith("fastrtps_port")}


def _run(mode: str) -> tuple[subprocess.CompletedProcess, set[str]]:
    from pen_hand.ros.domain import reserve_domain_id

    before = _segments()
    with reserve_domain_id() as free:  # a domain no graph run of this machine is on
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(free.domain))
        done = subprocess.run([sys.executable, "-c", NODE, mode], capture_output=True, text=True, env=env, timeout=120)
    return done, _segments() - before


@pytest.mark.skipif(not SHM.is_dir(), reason="no /dev/shm: Fast DDS uses no shared memory here")
def test_end_process_keeps_the_exit_code_and_the_output_and_leaves_no_shared_memory():
    done, left = _run("end")
    assert done.returncode == 3, done.stderr
    assert done.stdout.strip() == "flushed at the end"  # Python's buffer flushed before the exit
    assert left == set(), left
    bare, leaked = _run("bare")
    assert bare.returncode == 0, bare.stderr
    assert leaked, "a bare os._exit left no segment: this test could not tell"
    for name in leaked:  # the control's leftovers, removed (no process owns them)
        (SHM / name).unlink(missing_ok=True)
