"""What every node of the graph does the same way: the thin rclpy shell.

This is the one module of ``pen_common`` that imports rclpy.  The cores
(``params``, ``records``, ``wire``, ``graph`` and the plant, sensor,
estimator and controller modules) never import it; only the node modules
(``*_node.py``) and the recorder do.

A :class:`ShellNode`

* declares every parameter of its section of ``config/pen_hand.yaml`` (and the
  shared ``/**`` ones) with a ``ParameterDescriptor``: type, range from
  :data:`pen_common.core.schema.SCHEMA`, derived from the declarations of
  :mod:`pen_common.core.sections` (``FloatingPointRange`` / ``IntegerRange``),
  description with the unit and source;
* builds its :class:`~pen_common.core.params.Config` from the declared values with
  :func:`pen_common.ros.parameters.node_config` (the same rules as ``load_config``) and
  exits with the reason if they are bad;
* refuses a runtime ``set_parameters`` that breaks a rule, with the reason
  (``add_on_set_parameters_callback``); values of the few live keys (declared
  ``live=True``, each with a finite range) are applied, every other key is read at start-up only: declared
  ``read_only`` (``ros2 param describe``: "Read only: true"), so ROS itself
  refuses a set of it;
* creates its publishers and subscriptions from :data:`pen_common.ros.graph.TOPICS`
  (names, types, QoS); its per-sample inputs and its sim time (``/clock``) accept
  only each topic's expected publisher (:attr:`ShellNode.gate`, :mod:`pen_common.ros.senders`),
  and it announces itself only once it knows them;
* announces on ``/diagnostics`` (status ``<node>: graph``, level OK) once every
  endpoint of its own has matched its peers (the recorder ``pen_hand`` among
  them only with ``wait_for_recorder: true``, which ``pen-hand run`` sets),
  repeatedly until its first input arrives, so that the simulator starts
  stepping only on a connected graph.

Why this file is over 300 lines: it is the base every node shares (parameters, endpoints, refusals,
readiness); the accepted senders live in :mod:`pen_common.ros.senders`.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import math
import threading
from collections.abc import Callable, Iterable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMessage

from pen_common.core.params import ConfigError, check_value
from pen_common.core.schema import SCHEMA, SHARED, Spec, node_specs
from pen_common.core.validate import InvalidMessage, Rejections
from pen_common.ros import graph
from pen_common.ros.inbound import check_input
from pen_common.ros.parameters import node_config
from pen_common.ros.senders import SenderGate
from pen_common.ros.stage_timing import StageTiming
from pen_common.ros.sync import StampSync

#: the name of a node's refusal status on /diagnostics: ``<node>: refused`` (WARN, the topic, reason, count, publishers)
REFUSED_STATUS = "refused"

_PTYPE = {
    "float": (Parameter.Type.DOUBLE, ParameterType.PARAMETER_DOUBLE),
    "int": (Parameter.Type.INTEGER, ParameterType.PARAMETER_INTEGER),
    "bool": (Parameter.Type.BOOL, ParameterType.PARAMETER_BOOL),
    "str": (Parameter.Type.STRING, ParameterType.PARAMETER_STRING),
    "float_list": (Parameter.Type.DOUBLE_ARRAY, ParameterType.PARAMETER_DOUBLE_ARRAY),
}
_INT64_MAX = 2**63 - 1


def qos_profile(q: graph.Qos) -> QoSProfile:
    """The rclpy QoSProfile of a :class:`pen_common.ros.graph.Qos`."""
    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE if q.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE if q.durability == "volatile" else DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST if q.history == "keep_last" else HistoryPolicy.KEEP_ALL,
        depth=q.depth,
    )


def message_class(type_name: str):
    """``sensor_msgs/msg/JointState`` -> the Python message class."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def descriptor(name: str, spec: Spec, read_only: bool = False) -> ParameterDescriptor:
    """ParameterDescriptor of one schema entry (closed ROS range; open ends are
    checked by the on-set callback, which gives the schema's reason).

    ``read_only``: the node reads the parameter at start-up only (every key
    but a node's live ones); ROS then refuses any set itself ("Trying to set a
    read-only parameter"), and ``ros2 param describe`` says "Read only: true".
    The range stays: it is what the parameter file may hold.
    """
    d = ParameterDescriptor(
        name=name,
        type=_PTYPE[spec.kind][1],
        description=f"{spec.doc}{' ' + spec.source if spec.source else ''}; allowed: {spec.allowed()}",
        read_only=read_only,
    )
    if read_only:
        d.additional_constraints = f"read at start-up only: restart the graph with pen-hand run --set {name}=<value>"
    if spec.kind == "float" and (spec.lo is not None or spec.hi is not None):
        d.floating_point_range = [
            FloatingPointRange(
                from_value=float(spec.lo) if spec.lo is not None else -math.inf,
                to_value=float(spec.hi) if spec.hi is not None else math.inf,
                step=0.0,
            )
        ]
    elif spec.kind == "int" and (spec.lo is not None or spec.hi is not None):
        d.integer_range = [
            IntegerRange(
                from_value=int(spec.lo) if spec.lo is not None else -_INT64_MAX,
                to_value=int(spec.hi) if spec.hi is not None else _INT64_MAX,
                step=1,
            )
        ]
    return d


def locked_call(lock, callback: Callable, args: tuple, kwargs: dict):
    """``callback(*args, **kwargs)`` holding ``lock`` (the stall probe counts a thread whose innermost frame
    is this one as waiting for the lock, not as busy in a callback)."""
    with lock:
        return callback(*args, **kwargs)


def steady_clock() -> Clock:
    """A wall (steady) clock for timers that must run without /clock."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class ShellNode(Node):
    """Base of the four nodes (and the recorder): parameters, endpoints, readiness.

    Parameters
    ----------
    name : str
        Node name (``pen_sim``, ...); its parameter section is
        :data:`pen_common.ros.graph.SECTION` of it.
    live : iterable of str, optional
        Keys accepted at run time (default: those declared ``live=True``);
        :meth:`on_config_change` receives the new Config.  Every other key is
        declared read-only (refused by ROS).
    extra : dict
        Run-time options that are not physics (``clock_mode``...): name ->
        (default, ParameterDescriptor).

    Notes
    -----
    Its identified subscriptions (every per-sample input and ``/clock``) call back on their taking
    thread (:mod:`pen_common.ros.identified`), its timers, parameter changes and plain subscriptions
    on the executor's: each holds :attr:`callback_lock` while it runs, so the node's own callbacks never
    overlap, as on one thread (rclpy's parameter services and its time source's parameter check run
    outside it and touch none of the node's state).
    """

    #: the identified subscriptions' taking thread pauses this long after a wake-up that took samples [s]
    #: (:class:`pen_common.ros.identified.IdentifiedTaker`): 0 for a node, whose answer the loop waits for
    TAKE_PAUSE_S = 0.0

    def __init__(self, name: str, live: Iterable[str] | None = None, extra: dict | None = None, **kwargs):
        #: held by every callback of this node, whichever thread runs it (class notes)
        self.callback_lock = threading.RLock()
        super().__init__(name, **kwargs)
        if self.get_name() != name:
            # the graph's tables (its topics' publishers, who is trusted on each) name its nodes: a renamed one
            # failed later with a KeyError
            self._die(
                f"node renamed to '{self.get_name()}' (-r __node:=...): the graph's nodes are trusted by name; "
                f"allowed: the name '{name}'"
            )
        self.section = graph.SECTION[name]
        self.specs = node_specs(self.section)
        self.live = set(live) if live is not None else {key for key, spec in self.specs.items() if spec.live}
        self.extra_names = set()
        values = {}
        for key, spec in self.specs.items():
            if key == "use_sim_time":  # declared by rclpy itself
                values[key] = self.get_parameter(key).value
                continue
            allowed = spec.allowed() + (" (a float: write it with a decimal point)" if spec.kind == "float" else "")
            desc = descriptor(key, spec, read_only=key not in self.live)
            self._declare(key, _PTYPE[spec.kind][0], desc, spec.kind, allowed)
            try:
                values[key] = self.get_parameter(key).value
            except Exception:  # uninitialised: the file lacks it
                values[key] = None
        missing = [k for k, v in values.items() if v is None]
        if missing:
            self._die(
                f"missing parameter(s) {', '.join(missing)}: pass the one parameter file with "
                f"--ros-args --params-file config/pen_hand.yaml"
            )
        extra = dict(extra or {})
        extra["timing_log"] = (
            "",
            ParameterDescriptor(
                description="file to write this node's per-sample wall-clock instants to when it stops "
                "(empty: none); the orchestrator sets it to logs/<node>.timing.json",
                read_only=True,
            ),
        )
        if name != graph.RECORDER:
            extra["wait_for_recorder"] = (
                False,
                ParameterDescriptor(
                    description=f"wait until the recorder {graph.RECORDER} subscribes to this node's topics (pen_sim: "
                    "and has announced) before the first sample; pen-hand run and the launch file's record:=true "
                    "set it; default false: nodes started by hand run without a recorder",
                    read_only=True,
                ),
            )
        for key, (default, desc) in extra.items():
            kind = "float" if isinstance(default, float) else "int" if type(default) is int else ""
            self._declare(key, default, desc, kind, desc.description)
            self.extra_names.add(key)
        self.check_overrides()  # every parameter is declared now: one given that is not is refused
        self.wait_for_recorder = bool(name != graph.RECORDER and self.get_parameter("wait_for_recorder").value)
        try:
            self.cfg = node_config(name, values, source=f"node {name} parameters")
        except ConfigError as exc:
            self._die(str(exc))
        #: live parameter changes refused (each logged with its reason)
        self.live_refused = 0
        self.add_on_set_parameters_callback(self.locked(self._on_set_parameters))
        self.pubs: dict[str, Any] = {}
        self.subs: dict[str, Any] = {}
        self.started = False
        self.timing = StageTiming(name)
        self.timing_log = str(self.get_parameter("timing_log").value)
        self._diag_pub = None
        self.rejections = Rejections()
        self._ready_timer: Timer | None = None
        self._announced = False
        self._gate: SenderGate | None = None
        self._clock_from_sim_only()

    def _clock_from_sim_only(self) -> None:
        """Sim time from ``pen_sim``'s ``/clock`` alone: rclpy's time source subscribes to anyone's, so a
        stranger's clock far ahead (or going back) would move this node's time, its timers and the
        future-stamp check; its subscription is replaced by one of :attr:`gate` that feeds it."""
        source = getattr(self, "_time_source", None)
        sub = getattr(source, "_clock_sub", None)
        if source is None or sub is None:
            return
        self.destroy_subscription(sub)
        source._clock_sub = None
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)  # rclpy's own time source QoS
        # first: the time now goes ahead of the samples queued (after a stall, the backlog is checked against
        # the clock and answered at the tick it is answered in, not at the clock of before the stall)
        self._clock_entry = self.gate.subscribe(
            ClockMessage, graph.CLOCK_TOPIC, qos, lambda msg, gid: source.clock_callback(msg), first=True
        )

    def _declare(self, key: str, default, desc: ParameterDescriptor, kind: str, allowed: str) -> None:
        """Declare ``key``; a given value rclpy refuses ends the node in one line naming it and ``allowed``.

        The file's or the command line's value: a number of the other kind is read as the loader reads it
        (:meth:`_as_declared`); out of range (``-p gravity:=-1.0``), rclpy said it with a traceback."""
        self._as_declared(key, kind)
        try:
            self.declare_parameter(key, default, desc)
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            given = self._parameter_overrides.get(key)
            shown = given.value if given is not None else "?"
            self._die(
                f"parameter '{key}' = {shown!r}: {type(exc).__name__.removesuffix('Exception')}; allowed: {allowed}"
            )

    def _as_declared(self, key: str, kind: str) -> None:
        """A number given as the other kind, read as the loader reads it (:func:`pen_common.core.spec.check_value`):
        ``gravity: 10`` as 10.0, ``delay_seed: 1.0`` as 1; rclpy refused both, so a file the in-process run
        took stopped every node with a traceback."""
        given = self._parameter_overrides.get(key)
        if given is None:
            return
        v = given.value
        if kind == "float" and given.type_ == Parameter.Type.INTEGER:
            self._parameter_overrides[key] = Parameter(key, Parameter.Type.DOUBLE, float(v))
        elif kind == "int" and given.type_ == Parameter.Type.DOUBLE and math.isfinite(v) and float(v).is_integer():
            self._parameter_overrides[key] = Parameter(key, Parameter.Type.INTEGER, int(v))

    def check_overrides(self) -> None:
        """Every parameter given to this node (its file's ``/**`` and own sections, ``-p``) is one it declares:
        rclpy ignores the others, so a misspelt key (``-p reference.frequncy:=12.0``) left the default in force
        without a word.  Called once every parameter is declared, before any endpoint is made."""
        declared = set(self._parameters)
        unknown = sorted(
            k for k in self._parameter_overrides if k not in declared and not k.startswith("qos_overrides.")
        )
        if unknown:
            near = difflib.get_close_matches(unknown[0], sorted(declared), n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            self._die(
                f"parameter '{unknown[0]}' is not one of {self.get_fully_qualified_name()}'s{hint}"
                + (f", nor {len(unknown) - 1} other(s): {', '.join(unknown[1:4])}" if len(unknown) > 1 else "")
                + "; allowed: the keys of docs/reference/parameters.md"
            )

    @property
    def gate(self) -> SenderGate:
        """This node's identified subscriptions: each input accepted from its expected publisher only
        (:mod:`pen_common.ros.senders`)."""
        if self._gate is None:
            self._gate = SenderGate(self, self.refuse, self.TAKE_PAUSE_S)
        return self._gate

    # ------------------------------------------------------------ parameters
    def _die(self, reason: str) -> None:
        self.get_logger().fatal(reason)
        raise SystemExit(f"{self.get_name()}: {reason}")

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = {k: v for k, v in self._current_values().items()}
        changed = []
        for p in params:
            if p.name in self.extra_names or p.name not in self.specs:
                continue
            if p.name == "use_sim_time":
                if p.value is not True:
                    return self._refused("use_sim_time: the graph runs on /clock; allowed: true")
                continue
            spec = self.specs[p.name]
            where = SHARED if p.name in SCHEMA[SHARED] else self.section
            try:
                values[p.name] = check_value(where, p.name, p.value, spec)
            except ConfigError as exc:
                return self._refused(str(exc))
            if values[p.name] != self._current_values()[p.name]:
                changed.append(p.name)
        try:
            cfg = node_config(self.get_name(), values, source=f"set_parameters on {self.get_name()}")
        except ConfigError as exc:
            return self._refused(str(exc))
        frozen = [k for k in changed if k not in self.live]
        if frozen:
            return self._refused(
                f"parameter(s) {', '.join(frozen)} are read at start-up only; restart the graph with "
                f"pen-hand run --set {frozen[0]}=<value>"
                + (f" (live: {', '.join(sorted(self.live))})" if self.live else "")
            )
        unread = self.refuse_live(changed)
        if unread is not None:
            return self._refused(unread)
        if changed:
            self.cfg = cfg
            self.on_config_change(cfg)
            # every live change in the log (and the bag's /rosout), with the sim time it applies from
            self.get_logger().info(
                "live change at t = {:.3f} s: {}".format(
                    self.get_clock().now().nanoseconds * 1e-9, ", ".join(f"{k} = {values[k]!r}" for k in changed)
                )
            )
        return SetParametersResult(successful=True)

    def _refused(self, reason: str) -> SetParametersResult:
        self.live_refused += 1
        self.get_logger().warning(f"live change refused: {reason}")
        return SetParametersResult(successful=False, reason=reason)

    def refuse_live(self, changed: list[str]) -> str | None:
        """Why a live change of ``changed`` (declared live, values valid) is refused, or None: a node whose
        current core does not read some of them says so (the controller of another kind)."""
        return None

    def _current_values(self) -> dict[str, Any]:
        return {key: self.cfg.sections[SHARED if key in SCHEMA[SHARED] else self.section][key] for key in self.specs}

    def write_timing(self) -> None:
        """Write the per-sample instants to ``timing_log`` (when set); called when the node stops."""
        if self.timing_log:
            try:
                self.timing.write(self.timing_log)
            except OSError as exc:
                self.get_logger().warning(f"could not write {self.timing_log}: {exc}")

    def on_config_change(self, cfg) -> None:
        """Apply a validated change of a live key (override in a node)."""

    # ------------------------------------------------------------- endpoints
    def make_publishers(self) -> None:
        for t in graph.published_by(self.get_name()):
            if t.name == graph.DIAGNOSTICS_TOPIC:
                continue
            self.pubs[t.name] = self.create_publisher(message_class(t.type), t.name, qos_profile(t.qos))

    def locked(self, callback: Callable) -> Callable:
        """``callback`` holding :attr:`callback_lock` while it runs (its signature kept: rclpy inspects a
        timer callback's to decide what to pass it)."""
        lock = self.callback_lock

        @functools.wraps(callback)
        def run(*args, **kwargs):
            return locked_call(lock, callback, args, kwargs)

        return run

    def create_timer(self, timer_period_sec, callback, *args, **kwargs) -> Timer:
        """rclpy's ``create_timer``, the callback holding :attr:`callback_lock`.

        A timer on the node's ROS clock (no ``clock=``) is best made at start-up: the EventsExecutor
        registers a time-jump callback on that clock for its first such timer, on the executor's thread,
        while ``/clock`` sets the clock on the taking thread (rcl's list of jump callbacks has no lock)."""
        return super().create_timer(timer_period_sec, self.locked(callback), *args, **kwargs)

    def subscribe(self, topic: str, callback: Callable, raw: bool = False):
        t = graph.TOPIC[topic]
        sub = self.create_subscription(message_class(t.type), topic, self.locked(callback), qos_profile(t.qos), raw=raw)
        self.subs[topic] = sub
        return sub

    def subscribe_synced(self, topics: Iterable[str], on_sample: Callable) -> None:
        """Subscribe to ``topics`` and call ``on_sample(messages)`` once per sample:
        when a message of the same stamp has arrived on every one of them (in
        ``topics`` order).  Each stage of the lockstep chain waits this way.

        A message that fails :func:`pen_common.ros.inbound.check_input` (bad
        stamp, a stamp ahead of this node's clock, wrong shape, non-finite) is
        refused (:meth:`refuse`) before it can enter a sample; a message from anyone but the topic's
        expected publisher never reaches it (:attr:`gate`)."""
        topics = tuple(topics)
        sync = StampSync(len(topics))
        noted = 0  # sync.dropped when last noted

        timing = self.timing

        def on_input(slot: int, msg) -> None:
            nonlocal noted
            topic = topics[slot]
            try:
                stamp = check_input(topic, msg, self.get_clock().now().nanoseconds)
            except InvalidMessage as exc:
                self.refuse(topic, str(exc))
                return
            row = sync.add(slot, stamp, msg)
            if sync.dropped != noted:
                # a late partial sample superseded by a newer one (real time, a stage behind): noted, so that the
                # timing log accounts for every sample this node never completed
                noted = sync.dropped
                for old in sync.drained():
                    timing.note(old, "superseded", 1)
            if row is not None:
                # started: the first whole sample (a stray message, refused or not, must not end the announcements)
                self.started = True
                timing.mark(stamp, "in")
                on_sample(row)
                timing.mark(stamp, "out")

        def on_slot(slot: int) -> Callable[[Any, str], None]:
            return lambda msg, gid: on_input(slot, msg)

        for slot, topic in enumerate(topics):
            t = graph.TOPIC[topic]
            # only the topic's expected publisher's messages come through (a stranger's are counted)
            self.subs[topic] = self.gate.subscribe(
                message_class(t.type), topic, qos_profile(graph.reader_qos(t.qos)), on_slot(slot)
            )

    def publishers_of(self, topic: str) -> str:
        """Who publishes ``topic`` now (the nodes the DDS graph names, those outside the topic table marked)."""
        try:
            infos = self.get_publishers_info_by_topic(topic)
        except Exception:  # the graph query itself failed: say so rather than fail the refusal
            return "an unknown publisher"
        expected = {graph.TOPIC[topic].publisher} if topic in graph.TOPIC else set()
        names = []
        for info in infos:
            name = info.node_name
            gid = "".join(f"{b:02x}" for b in info.endpoint_gid)[:32]
            names.append(f"/{name} (gid {gid})" + ("" if name in expected else " [not in the topic table]"))
        return "publisher(s) " + ", ".join(sorted(set(names))) if names else "an unknown publisher"

    def refuse(self, topic: str, reason: str, publisher: str = "", n: int = 1) -> None:
        """Count ``n`` refused messages of ``topic``; warn (and report on /diagnostics) at most once a second per
        topic.

        ``publisher``: who sent it, when the node knows (a GID-identified subscription); else the
        topic's publishers are named."""
        now = self.get_clock().now().nanoseconds
        text = self.rejections.note(topic, reason, publisher, steady_clock().now().nanoseconds * 1e-9, n)
        if text is None:
            return
        who = f"publisher {publisher}" if publisher else self.publishers_of(topic)
        self.rejections.last[topic]["publisher"] = who
        self.get_logger().warning(text if publisher else f"{text}; {who}")
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(max(0, now), 1_000_000_000)
        msg.status = [
            DiagnosticStatus(
                level=DiagnosticStatus.WARN,
                name=f"{self.get_name()}: {REFUSED_STATUS}",
                hardware_id="pen_hand",
                message=f"{topic}: {reason}",
                values=[
                    KeyValue(key="topic", value=topic),
                    KeyValue(key="reason", value=reason),
                    KeyValue(key="refused", value=repr(self.rejections.counts[topic])),
                    KeyValue(key="publishers", value=who),
                ],
            )
        ]
        self.diagnostics_publisher().publish(msg)

    def publish_all(self, publish_list) -> None:
        for pub, msg in publish_list:
            pub.publish(msg)

    def diagnostics_publisher(self):
        if self._diag_pub is None:
            t = graph.TOPIC[graph.DIAGNOSTICS_TOPIC]
            self._diag_pub = self.create_publisher(DiagnosticArray, t.name, qos_profile(t.qos))
        return self._diag_pub

    def unmatched(self) -> list[str]:
        """Own endpoints not yet matched with every peer the topic table names
        (the recorder counted only with ``wait_for_recorder``)."""
        out = []
        for name, pub in self.pubs.items():
            subscribers = graph.TOPIC[name].subscribers
            need = len(subscribers) - int(graph.RECORDER in subscribers and not self.wait_for_recorder)
            if pub.get_subscription_count() < need:
                out.append(f"{name} ({pub.get_subscription_count()}/{need} subscribers)")
        for name, sub in self.subs.items():
            if name == graph.DIAGNOSTICS_TOPIC:
                continue
            if sub.get_publisher_count() < 1:
                out.append(f"{name} (no publisher)")
        clock = getattr(self, "_clock_entry", None)
        if clock is not None and clock.get_publisher_count() < 1:
            # the sim time too: a /clock reader matched after the first steps leaves this node's clock at 0 while
            # the samples' stamps pass it, and past FUTURE_SLACK_NS every input is refused as ahead of it (seen once)
            out.append(f"{graph.CLOCK_TOPIC} (no publisher)")
        if self._gate is not None:  # whom to accept must be known before the first sample
            out += self._gate.waiting()
        return out

    def destroy_node(self) -> None:
        if self._gate is not None:
            self._gate.destroy()  # its taking thread first
        super().destroy_node()

    def start_ready_announcements(self, period: float = 0.05) -> None:
        """Publish ``<node>: graph`` OK on /diagnostics while every own endpoint is
        matched, until :attr:`started` (first input) is set."""
        pub = self.diagnostics_publisher()
        self.get_logger().info("endpoints created: waiting until they are matched")

        def tick():
            if self.started:
                self.destroy_timer(self._ready_timer)
                return
            if self.unmatched():
                return
            if not self._announced:
                self._announced = True
                self.get_logger().info("every endpoint matched: announcing on /diagnostics")
            msg = DiagnosticArray()
            msg.status = [
                DiagnosticStatus(
                    level=DiagnosticStatus.OK,
                    name=f"{self.get_name()}: {graph.READY_STATUS}",
                    message="connected",
                    hardware_id="pen_hand",
                )
            ]
            pub.publish(msg)

        self._ready_timer = self.create_timer(period, tick, clock=steady_clock())
