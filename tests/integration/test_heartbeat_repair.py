"""A sample lost in transport is sent again within the ``localhost`` profile's heartbeat period
(:data:`pen_hand.ros.domain.HEARTBEAT_PERIOD_S`), not Fast DDS's default 3 s.

A reliable writer sends a lost sample again once a heartbeat has told the reader of it: one piggybacked
on its data now and then, else the periodic one.  Here a reader's shared-memory port holds 4 messages
(Fast DDS's default: 512), so a burst of 300 loses many of them in transport, as a full port does under a
flood of strangers' messages (a lockstep run waits for each one; a flooded run in CI was stopped past the
hang limit, which this fits).  Three bursts, 1.2 s apart, from one process to another: with the run's
profile each is complete within :data:`COMPLETE_S`.  The control, the same profile without its
``data_writer`` section (Fast DDS's default period), shows that samples were lost and that the periodic
heartbeat is what repairs the last of them: a 3 s period cannot put a heartbeat within
:data:`COMPLETE_S` after each of three bursts 1.2 s apart; a control whose bursts were all complete in
time lost nothing that needed it (the port emptied as fast as it was filled) and skips the test, which
would prove nothing.  Real rclpy processes over DDS on loopback."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time

import pytest

from pen_hand.ros import domain

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.exclusive]

BURSTS, PER_BURST, GAP_S = 3, 300, 1.2
#: a burst counts as repaired in time when its last sample arrived this long after it was sent at most [s]
COMPLETE_S = 1.0

READER = """
import json, sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node("repair_reader")
got = {}
node.create_subscription(Int32, "/repair", lambda m: got.setdefault(m.data, time.monotonic()),
                         QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
print("up", flush=True)
end = time.monotonic() + float(sys.argv[2])
while node.count_publishers("/repair") < 1 and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.02)
print("matched", flush=True)  # this reader takes the writer's samples from now on
while time.monotonic() < end and len(got) < int(sys.argv[3]):
    rclpy.spin_once(node, timeout_sec=0.02)
print(json.dumps(got), flush=True)
"""

WRITER = """
import json, sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node("repair_writer")
pub = node.create_publisher(Int32, "/repair", QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
deadline = time.monotonic() + 60
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.01)
sys.stdin.readline()  # the reader has matched this writer too (the test's word)
sent, k = {}, 0
for _ in range(int(sys.argv[2])):
    t = time.monotonic()
    for _ in range(int(sys.argv[3])):
        pub.publish(Int32(data=k))
        sent[k] = t
        k += 1
    time.sleep(float(sys.argv[4]))
print(json.dumps(sent), flush=True)
time.sleep(5.0)  # alive while the reader still asks for samples again
"""


def _profile(tmp_path, name: str, default_heartbeat: bool):
    xml = domain.loopback_profile_xml()
    xml, n = re.subn(r"(<type>SHM</type>)", r"\1\n        <port_queue_capacity>4</port_queue_capacity>", xml)
    assert n == 1
    if default_heartbeat:
        xml, n = re.subn(r"\s*<data_writer .*?</data_writer>", "", xml, flags=re.S)
        assert n == 1
    path = tmp_path / f"{name}.xml"
    path.write_text(xml)
    return path


def _start(profile, domain_id: int):
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT", "SKIP_DEFAULT_XML_FILE": "1"}
    env.update({k: str(profile) for k in domain.PROFILES_ENV})
    env.pop("RMW_IMPLEMENTATION", None)
    total = BURSTS * PER_BURST
    reader = subprocess.Popen(
        [sys.executable, "-c", READER, str(domain_id), "40", str(total)], env=env, stdout=subprocess.PIPE, text=True
    )
    assert reader.stdout is not None and reader.stdout.readline().strip() == "up"
    writer = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(domain_id), str(BURSTS), str(PER_BURST), str(GAP_S)],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert reader.stdout.readline().strip() == "matched"
    assert writer.stdin is not None
    writer.stdin.write("go\n")
    writer.stdin.flush()
    return reader, writer


def _completion(reader, writer) -> list[float]:
    """Per burst: its last sample's arrival after it was sent [s] (inf: a sample never came)."""
    try:
        got = {int(k): v for k, v in json.loads(reader.communicate(timeout=120)[0].splitlines()[-1]).items()}
        sent = {int(k): v for k, v in json.loads(writer.stdout.readline()).items()}
    finally:
        for p in (reader, writer):
            p.kill()
            p.wait()
    out = []
    for b in range(BURSTS):
        keys = range(b * PER_BURST, (b + 1) * PER_BURST)
        out.append(max((got[k] - sent[k] if k in got else float("inf")) for k in keys))
    return out


def test_a_sample_lost_in_a_full_port_is_sent_again_within_the_profile_s_heartbeat(tmp_path):
    with domain.reserve_domain_id() as ours, domain.reserve_domain_id() as control:
        t0 = time.monotonic()
        runs = {
            "profile": _start(_profile(tmp_path, "profile", False), ours.domain),
            "control": _start(_profile(tmp_path, "control", True), control.domain),
        }
        done = {name: _completion(*procs) for name, procs in runs.items()}
    took = time.monotonic() - t0
    if max(done["control"]) <= COMPLETE_S:
        # the reader's thread emptied the port as fast as the writer filled it: nothing lost, nothing to repair
        pytest.skip(f"no burst of the control lost a sample on this machine: {done}")
    # the control: samples were lost, and only its 3 s heartbeat repaired them; the profile's 0.1 s did
    assert all(c < COMPLETE_S for c in done["profile"]), (done, took)
    print(f"bursts complete after [s]: { ({k: [round(c, 3) for c in v] for k, v in done.items()}) }")
