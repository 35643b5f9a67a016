"""A node process that stopped cleanly ends without the interpreter's teardown (``spin.end_process``) and still
leaves nothing behind: its ROS context is finalised first, so Fast DDS deletes its participant and the
participant's shared-memory segments.  A bare ``os._exit`` in the same place leaves them (the control).
(A bare node: one of the graph's is held by its taking threads and its EventsExecutor, and keeps its
participant; docs/architecture.md, "Stops".)"""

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
from pen_hand.ros.shm import owned_by
print(*sorted(b for b in owned_by(os.getpid()) if not b.startswith("fastrtps_port")), file=sys.stderr, flush=True)
if sys.argv[1] == "bare":
    os._exit(0)
node.destroy_node()
rclpy.try_shutdown()
print("flushed at the end", flush=False)
from pen_common.ros.spin import end_process
end_process(3)
"""


def _run(mode: str) -> tuple[subprocess.CompletedProcess, set[str]]:
    """The child's run and its own segments' files still in /dev/shm after it ended.

    Only its own: another test's graph (make test's other workers) makes and deletes segments meanwhile.  The
    child names the segments it holds (``shm.owned_by``; the shared port files outlive any one process)."""
    from pen_hand.ros.domain import reserve_domain_id
    from pen_hand.ros.shm import files_of

    with reserve_domain_id() as free:  # a domain no graph run of this machine is on
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(free.domain))
        done = subprocess.run([sys.executable, "-c", NODE, mode], capture_output=True, text=True, env=env, timeout=120)
    owned = done.stderr.strip().splitlines()[-1].split() if done.stderr.strip() else []
    assert owned and all(b.startswith("fastrtps_") for b in owned), done.stderr  # it had segments to leave
    files = {name for base in owned for name in sum(files_of(base), [])}
    return done, {name for name in files if (SHM / name).exists()}


@pytest.mark.skipif(not SHM.is_dir(), reason="no /dev/shm: Fast DDS uses no shared memory here")
def test_end_process_keeps_the_exit_code_and_the_output_and_leaves_no_shared_memory():
    done, left = _run("end")
    assert done.returncode == 3, done.stderr
    assert done.stdout.strip() == "flushed at the end"  # Python's buffer flushed before the exit
    assert left == set(), left
    bare, leaked = _run("bare")
    assert bare.returncode == 0, bare.stderr
    assert leaked, "a bare os._exit left no segment: this test could not tell"
    for name in leaked:  # the control's leftovers, removed (their process is gone; nobody else's are touched)
        (SHM / name).unlink(missing_ok=True)
