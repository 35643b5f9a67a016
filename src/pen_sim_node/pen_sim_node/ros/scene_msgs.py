"""The viewer's messages of one sample: ``/tf``, ``/tf_static``, ``/sim/markers`` and ``/robot_description``.

Conversion only: what they hold is :mod:`pen_common.core.viewer` (frames and
markers of the state) and :mod:`pen_common.core.urdf` (the description of the
run's configuration).  The messages are made once and refilled every sample, as
:class:`pen_sim_node.ros.truth_msgs.TruthMessages` does.
"""

from __future__ import annotations

from geometry_msgs.msg import Point, TransformStamped
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from pen_common.core.params import Config
from pen_common.core.records import PlantTruth
from pen_common.core.scene import Dimensions
from pen_common.core.urdf import robot_description
from pen_common.core.viewer import MarkerSpec, Transform, markers, state_columns, static_transforms, transforms
from pen_common.ros import graph

__all__ = ["SceneMessages", "description_message", "static_tf_message", "tf_message", "marker_message"]

_KIND = {
    "cube": Marker.CUBE,
    "sphere": Marker.SPHERE,
    "cylinder": Marker.CYLINDER,
    "arrow": Marker.ARROW,
    "text": Marker.TEXT_VIEW_FACING,
}
_ACTION = {"add": Marker.ADD, "delete": Marker.DELETE}


def _stamp(msg, t_ns: int) -> None:
    msg.sec, msg.nanosec = divmod(int(t_ns), 1_000_000_000)


def _fill_transform(out: TransformStamped, tr: Transform, t_ns: int) -> None:
    _stamp(out.header.stamp, t_ns)
    out.header.frame_id = tr.parent
    out.child_frame_id = tr.child
    out.transform.translation.x, out.transform.translation.y, out.transform.translation.z = tr.x, tr.y, tr.z
    r = out.transform.rotation
    r.x, r.y, r.z, r.w = tr.quaternion()


def tf_message(items, t_ns: int, out: TFMessage | None = None) -> TFMessage:
    """A TFMessage of :class:`~pen_common.core.viewer.Transform` items stamped ``t_ns`` (refills ``out``)."""
    items = list(items)
    if out is None or len(out.transforms) != len(items):
        out = TFMessage(transforms=[TransformStamped() for _ in items])
    for msg, tr in zip(out.transforms, items):
        _fill_transform(msg, tr, t_ns)
    return out


def static_tf_message() -> TFMessage:
    """``/tf_static``: the description's fixed joints (stamped 0: valid at every time)."""
    return tf_message(static_transforms(), 0)


def _fill_marker(out: Marker, spec: MarkerSpec, t_ns: int) -> None:
    _stamp(out.header.stamp, t_ns)
    out.header.frame_id = graph.WORLD
    out.ns, out.id = spec.ns, spec.id
    out.type, out.action = _KIND[spec.kind], _ACTION[spec.action]
    p = out.pose.position
    p.x, p.y, p.z = spec.position
    tr = Transform("", "", yaw=spec.yaw)
    o = out.pose.orientation
    o.x, o.y, o.z, o.w = tr.quaternion()
    out.scale.x, out.scale.y, out.scale.z = spec.scale
    out.color.r, out.color.g, out.color.b, out.color.a = spec.rgba
    out.points = [Point(x=a, y=b, z=c) for a, b, c in spec.points]
    out.text = spec.text
    out.frame_locked = False


def marker_message(specs, t_ns: int, out: MarkerArray | None = None) -> MarkerArray:
    """A MarkerArray of :class:`~pen_common.core.viewer.MarkerSpec` items stamped ``t_ns`` (refills ``out``)."""
    specs = list(specs)
    if out is None or len(out.markers) != len(specs):
        out = MarkerArray(markers=[Marker() for _ in specs])
    for msg, spec in zip(out.markers, specs):
        _fill_marker(msg, spec, t_ns)
    return out


def description_message(cfg: Config) -> String:
    """``/robot_description``: the URDF of the run's configuration."""
    return String(data=robot_description(cfg))


class SceneMessages:
    """The per-sample viewer messages (``/tf``, ``/sim/markers``), refilled by :meth:`fill`."""

    def __init__(self, cfg: Config):
        self.dims = Dimensions.from_config(cfg)
        self.tf = TFMessage()
        self.markers = MarkerArray()
        self.by_topic = {graph.TF_TOPIC: self.tf, graph.MARKERS_TOPIC: self.markers}

    def fill(self, truth: PlantTruth, lost: bool) -> dict:
        """Copy the frames and markers of ``truth`` into the messages; returns ``{topic: message}``."""
        state = state_columns(truth)
        self.tf = tf_message(transforms(state), truth.t_ns, self.tf)
        self.markers = marker_message(markers(state, self.dims, lost), truth.t_ns, self.markers)
        self.by_topic = {graph.TF_TOPIC: self.tf, graph.MARKERS_TOPIC: self.markers}
        return self.by_topic
