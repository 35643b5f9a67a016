"""``pen-hand run --foxglove``: a real WebSocket client watches a real graph run (no mocks).

The client speaks the Foxglove WebSocket protocol with the ``websockets``
package: it offers the subprotocols ``foxglove.websocket.v1`` and
``foxglove.sdk.v1`` (the same protocol under its new name, which foxglove-sdk
servers select), reads ``serverInfo`` and ``advertise``, subscribes to the pen
pose and joint state channels (and the marker channel once the graph has one),
and decodes every message it receives with the schema the server advertised
for its channel, and nothing else: a fresh, empty typestore fed only that text.
"""

from __future__ import annotations

import json
import math
import signal
import struct
import time

import pytest

pytestmark = [pytest.mark.integration, pytest.mark.slow]  # graph runs: not in the fast loop

websockets_sync = pytest.importorskip("websockets.sync.client")

SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
POSE, JOINTS, REFERENCE = "/sim/pen/pose", "/sim/joint_states", "/pen/reference"
MARKERS_SCHEMA = "visualization_msgs/msg/MarkerArray"
#: messages to decode per subscribed channel
WANT = 20


def _decoder(channel: dict):
    """A decoder of one channel's payloads built from its advertised schema alone."""
    if channel["encoding"] == "json":
        assert channel["schemaEncoding"] == "jsonschema"
        json.loads(channel["schema"])  # the schema is JSON Schema text
        return lambda payload: json.loads(payload)
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg"), channel
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(channel["schema"], channel["schemaName"]))
    return lambda payload: store.deserialize_cdr(payload, channel["schemaName"])


def _watch(url: str, deadline: float) -> tuple[dict, dict, dict]:
    """Connect, subscribe, collect :data:`WANT` decoded messages per channel (or until ``deadline``)."""
    with websockets_sync.connect(url, subprotocols=SUBPROTOCOLS, max_size=None, open_timeout=30) as ws:
        assert ws.subprotocol in SUBPROTOCOLS
        info: dict = {}
        channels: dict[int, dict] = {}
        subscriptions: dict[int, dict] = {}  # subscription id -> channel
        decoders: dict[int, object] = {}
        got: dict[str, list] = {}
        while time.monotonic() < deadline:
            if subscriptions and all(len(got.get(c["topic"], ())) >= WANT for c in subscriptions.values()):
                break
            frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    info = op
                elif op["op"] == "advertise":
                    new = []
                    for c in op["channels"]:
                        channels[c["id"]] = c
                        if c["topic"] in (POSE, JOINTS, REFERENCE) or c["schemaName"] == MARKERS_SCHEMA:
                            sub = len(subscriptions) + 1
                            subscriptions[sub] = c
                            decoders[sub] = _decoder(c)
                            new.append({"id": sub, "channelId": c["id"]})
                    if new:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            assert frame[0] == 0x01, f"unexpected binary opcode {frame[0]}"  # messageData
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            channel = subscriptions[sub]
            got.setdefault(channel["topic"], []).append((log_time, decoders[sub](frame[13:])))
        return info, channels, got


#: simulated seconds of the lockstep run (it serves while it lasts: a few hundred samples)
LOCKSTEP_S = 3.0


@pytest.mark.parametrize("mode", ["keep-alive", "lockstep"])
def test_foxglove_client_sees_the_pen_and_the_hand(graph_run_factory, budget, tmp_path, mode):
    args = ["--keep-alive"] if mode == "keep-alive" else ["--duration", str(LOCKSTEP_S)]
    run = graph_run_factory(*args, "--foxglove", "--foxglove-port", "0", "--out", str(tmp_path / "run"))
    url = run.wait_for(r"Foxglove WebSocket server on (ws://127\.0\.0\.1:\d+)", budget.connect()).group(1)
    assert not url.endswith(":0")  # 0 asked for any free port: the one taken is printed
    deadline = time.monotonic() + budget.connect() + budget.run(2.0, realtime=True)
    t0 = time.monotonic()
    info, channels, got = _watch(url, deadline)
    watch_s = time.monotonic() - t0
    if mode == "keep-alive":
        run.proc.send_signal(signal.SIGINT)
    code = run.wait(timeout=budget.run(LOCKSTEP_S, realtime=True))

    assert info.get("name") == "pen-hand"
    topics = {c["topic"]: c for c in channels.values()}
    # every topic of the graph is advertised, with its ROS 2 type as schema name
    from pen_common.ros import graph

    for t in graph.TOPICS:
        assert topics[t.name]["schemaName"] == t.type, t.name
    for topic in (POSE, JOINTS, REFERENCE):
        assert len(got.get(topic, ())) >= WANT, f"{topic}: {len(got.get(topic, ()))} messages in {watch_s:.1f} s"
    for _, pose in got[POSE]:
        assert pose.header.frame_id == graph.WORLD
        p, o = pose.pose.position, pose.pose.orientation
        assert all(math.isfinite(v) for v in (p.x, p.y, o.z, o.w))
        assert abs(math.hypot(o.z, o.w) - 1.0) < 1e-9  # a planar yaw quaternion
        assert abs(p.x) < 0.07 and abs(p.y) < 0.07  # held between the fingertips
    for _, joints in got[JOINTS]:
        assert list(joints.name)[:3] == ["wrist_joint", "upper_finger_joint", "lower_finger_joint"]
        assert len(joints.position) == len(joints.name)
    # the reference is the controller's, from the wire, at each command's tick (the predictive one ramps in)
    from pen_common.core.params import load_config
    from pen_controller_node.core.select import make_controller

    reference = make_controller(load_config(tmp_path / "run" / "config.yaml")).reference
    for _, ref in got[REFERENCE]:
        assert list(ref.name) == [graph.REFERENCE_JOINT]
        t = ref.header.stamp.sec + ref.header.stamp.nanosec * 1e-9
        assert ref.position[0] == pytest.approx(reference(t)[0], abs=1e-12)
        assert ref.velocity[0] == pytest.approx(reference(t)[1], abs=1e-9)
    markers = [c for c in channels.values() if c["schemaName"] == MARKERS_SCHEMA]
    for c in markers:  # the scene's markers, once the graph publishes them
        assert len(got.get(c["topic"], ())) >= WANT, c["topic"]
        for _, array in got[c["topic"]]:
            assert all(m.header.frame_id for m in array.markers)
    assert code == 0, run.output  # a lockstep run ends by itself, --keep-alive with Ctrl-C: exit 0


def _subscribe_and_collect(url: str, topics: set[str], deadline: float, want: int) -> dict[str, list]:
    """Connect, subscribe to ``topics``, collect decoded messages until each has ``want`` (or ``deadline``)."""
    with websockets_sync.connect(url, subprotocols=SUBPROTOCOLS, max_size=None, open_timeout=30) as ws:
        subscriptions: dict[int, dict] = {}
        decoders: dict[int, object] = {}
        got: dict[str, list] = {t: [] for t in topics}
        while time.monotonic() < deadline and not all(len(v) >= want for v in got.values()):
            try:
                frame = ws.recv(timeout=max(0.1, min(1.0, deadline - time.monotonic())))
            except TimeoutError:
                continue
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "advertise":
                    new = []
                    for c in op["channels"]:
                        if c["topic"] in topics:
                            sub = len(subscriptions) + 1
                            subscriptions[sub], decoders[sub] = c, _decoder(c)
                            new.append({"id": sub, "channelId": c["id"]})
                    if new:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            if frame[0] != 0x01:
                continue
            sub, _ = struct.unpack_from("<IQ", frame, 1)
            got[subscriptions[sub]["topic"]].append(decoders[sub](frame[13:]))
        return got


def test_a_late_viewer_gets_the_robot_description_and_the_static_frames(graph_run_factory, budget, tmp_path):
    """A client that connects once the graph has long published /robot_description and /tf_static (once,
    latched) still gets the latest of each on subscribing, as a late ROS subscriber would."""
    from pen_common.ros import graph

    run = graph_run_factory("--keep-alive", "--foxglove", "--foxglove-port", "0", "--out", str(tmp_path / "run"))
    url = run.wait_for(r"Foxglove WebSocket server on (ws://127\.0\.0\.1:\d+)", budget.connect()).group(1)
    run.wait_for("graph connected", budget.connect())
    deadline = time.monotonic() + budget.connect() + budget.run(2.0, realtime=True)
    # the run is well on (the latched topics long out) before the late viewer connects
    assert len(_subscribe_and_collect(url, {POSE}, deadline, WANT)[POSE]) >= WANT
    latched = {graph.DESCRIPTION_TOPIC, graph.TF_STATIC_TOPIC}
    got = _subscribe_and_collect(url, latched, time.monotonic() + budget.probe(10.0), 1)
    run.proc.send_signal(signal.SIGINT)
    code = run.wait(timeout=budget.run(LOCKSTEP_S, realtime=True))
    assert len(got[graph.DESCRIPTION_TOPIC]) == 1 and "<robot" in got[graph.DESCRIPTION_TOPIC][0].data
    (tf_static,) = got[graph.TF_STATIC_TOPIC]
    assert graph.WORLD in {t.header.frame_id for t in tf_static.transforms}  # world -> base_link and the fixed frames
    assert code == 0, run.output
