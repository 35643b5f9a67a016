"""``pen-hand run --foxglove``: the graph's topics, live, over the Foxglove WebSocket protocol (foxglove-sdk).

The server runs in the recorder's process (``foxglove_port``; ``pen-hand run`` checks the port is free
before anything starts, then hands it over) and forwards what the recorder
receives: every topic of :data:`pen_common.ros.graph.TOPICS` (and ``/rosout``,
``/parameter_events``) as the CDR bytes that reached it, never deserialised,
on one channel per topic with message encoding ``cdr`` and the topic's ROS 2
message definition as its schema (encoding ``ros2msg``, the definition
``rosbags`` writes into the bag's MCAP, so a live client and a bag reader see
the same schema).  A message's log time is its wall-clock receive time (a live
view's time; the bag's log time is sim time, and every plot of the layout uses
the header stamps, sim time, either way).

Why here and not a node of its own: the recorder already holds a raw
subscription to every topic, so forwarding costs one ``Channel.log`` of bytes
already in hand (the SDK queues them to each client off this thread); a node of
its own would be one more DDS participant, discovered late by the others
(docs/guide.md, "Watching it with the ros2 CLI": about 3 s), and would take every
message a second time.  Only the channels a client subscribed to cost
anything; without ``--foxglove`` nothing of this module is imported.

The reference q_r is one of those topics: ``/pen/reference`` (``sensor_msgs/JointState``,
position [q_r], velocity [q̇_r]) as the controller sent it with each command, so a live
``ros2 param set`` of the reference shows as it happened.

Late viewers: ROS keeps the last message of a transient-local ("latched") topic for a
subscriber that joins later (``/robot_description``, ``/tf_static``: published once, when the
graph starts); so does the bridge.  It keeps the latest message of each such topic and, when a
client subscribes to its channel, logs it again to that client alone (the SDK's ``sink_id``: a
WebSocket client's id), so a Foxglove app that connects mid-run still gets the robot model and
the fixed frames.  Subprotocols: foxglove-sdk 0.30.3 accepts ``foxglove.sdk.v1`` (and ``.v1.1``)
only; a client that offers nothing but the older ``foxglove.websocket.v1`` (the npm
``@foxglove/ws-protocol`` 0.8.0 client) is refused with HTTP 400 by the SDK, which has no option
to accept it (checked in its binary and by connecting, 2026-12-23).

The port: 8765 (Foxglove's default) unless told; 0 asks for any free port, the
port taken is printed (``ws://127.0.0.1:PORT``).  The server listens on
127.0.0.1 only.
"""

from __future__ import annotations

from typing import Any, Final

from pen_common.core.params import Config
from pen_common.ros import graph

__all__ = ["DEFAULT_PORT", "HOST", "REFERENCE_TOPIC", "LATCHED_TOPICS", "check_port", "FoxgloveBridge"]

#: Foxglove's default WebSocket port (ws://localhost:8765)
DEFAULT_PORT: Final = 8765
#: loopback only: a run is watched from this machine (or through an ssh tunnel)
HOST: Final = "127.0.0.1"
#: the reference q_r, a ROS topic of the graph like the others (the controller's, from the wire)
REFERENCE_TOPIC: Final = graph.REFERENCE_TOPIC
#: transient-local topics: their latest message is given to every client that subscribes later
LATCHED_TOPICS: Final = frozenset(t.name for t in graph.TOPICS if t.qos.durability == "transient_local")


def check_port(port) -> int:
    """``--foxglove-port`` as an int, or a ``ValueError`` naming it, its value and what is allowed."""
    try:
        value = int(port)
    except (TypeError, ValueError):
        value = -1
    if not 0 <= value <= 65535 or str(port).strip() != str(value):
        raise ValueError(f"--foxglove-port {port!r}: allowed: an integer from 0 (any free port) to 65535")
    return value


class FoxgloveBridge:
    """A Foxglove WebSocket server with one channel per topic of the graph.

    Parameters
    ----------
    cfg : Config
        The run's configuration (kept for the interface; every channel comes from the wire).
    port : int
        TCP port on 127.0.0.1; 0: any free one (:attr:`port` says which).

    Raises
    ------
    ValueError
        The port cannot be bound (in use), named with ``--foxglove-port``.
    """

    def __init__(self, cfg: Config, port: int = DEFAULT_PORT):
        import foxglove  # lazy: the viewer bridge's packages only when --foxglove asks for it
        from foxglove.websocket import ServerListener
        from rosbags.typesys import Stores, get_typestore

        self.context = foxglove.Context()
        typestore = get_typestore(Stores.ROS2_JAZZY)
        topics = [(t.name, t.type) for t in graph.TOPICS] + list(graph.INFRASTRUCTURE_TOPICS)
        self.channels: dict[str, Any] = {}
        for name, msgtype in topics:
            text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg", data=text.encode())
            self.channels[name] = foxglove.Channel(name, schema=schema, message_encoding="cdr", context=self.context)
        #: the latest (CDR bytes, log time) of each latched topic, for a client that subscribes later
        self.latest: dict[str, tuple[bytes, int]] = {}
        self.replayed = 0  # latched messages given again to a late subscriber
        bridge = self

        class LateViewers(ServerListener):
            def on_subscribe(self, client, channel) -> None:  # the SDK's thread
                bridge.replay_latched(channel.topic, client.id)

        try:
            self.server: Any = foxglove.start_server(
                name="pen-hand", host=HOST, port=port, context=self.context, server_listener=LateViewers()
            )
        except RuntimeError as exc:  # FoxgloveError: the port is taken
            raise ValueError(
                f"--foxglove-port {port}: cannot listen on {HOST}:{port} ({exc}); "
                "allowed: a free port, or 0 for any free port"
            ) from None
        self.port: int = int(self.server.port)
        self.forwarded = 0

    @property
    def url(self) -> str:
        return f"ws://{HOST}:{self.port}"

    def forward(self, topic: str, receive_ns: int, raw: bytes) -> None:
        """Log one received message (CDR bytes) on its topic's channel (the recorder calls it)."""
        channel = self.channels.get(topic)
        if channel is None:
            return
        if topic in LATCHED_TOPICS:
            self.latest[topic] = (raw, receive_ns)  # one tuple, replaced whole: read safely by replay_latched
        channel.log(raw, log_time=receive_ns)
        self.forwarded += 1

    def replay_latched(self, topic: str, client_id: int) -> None:
        """A client subscribed to ``topic``: if it is latched, log its latest message again to that client only
        (one that subscribes before the message exists gets it live, as every client)."""
        latest = self.latest.get(topic)
        channel = self.channels.get(topic)
        if latest is None or channel is None:
            return
        raw, log_time = latest
        channel.log(raw, log_time=log_time, sink_id=client_id)
        self.replayed += 1

    def close(self) -> None:
        """Stop the server (idempotent)."""
        server, self.server = getattr(self, "server", None), None
        if server is not None:
            server.stop()
