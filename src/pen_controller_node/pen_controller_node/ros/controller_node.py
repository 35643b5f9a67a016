"""``pen_controller``: the hand's controller (study section 5, or the delay-tolerant one) as a ROS 2 node.

A thin shell over the controller core that ``pen_controller.kind`` selects
(:func:`pen_controller_node.core.select.make_controller`: ``study`` = eqs 5.3
and 5.10; ``predictive`` = the delay-tolerant controller; the joint servo of
eq 5.1 runs in the hand).  It subscribes to the perceived topics and the
estimator's (never ``/sim/...``) and, once per perceived sample, publishes the
command twice: ``std_msgs/Float64MultiArray`` [T, F, F'] on
``/hand_effort_controller/commands`` (what ros2_control's
``effort_controllers/JointGroupEffortController`` takes) and its stamped twin
on ``/hand_effort_controller/commands_stamped`` (``sensor_msgs/JointState``,
header stamp = the control tick it answers), and beside it the reference
q_r, q̇_r of that tick on ``/pen/reference`` (so a live change is recorded).

The control tick ``now`` (the reference's time and the command's stamp):
``clock_mode: lockstep`` counts the perceived samples (sample k is at
k T_s: exactly one arrives per tick, so the tick is known without reading a
clock and the graph stays bit-identical to the in-process loop);
``clock_mode: realtime`` reads the node's clock (sim time on ``/clock``).

In real time the controller also keeps its own control clock: a timer of one
sensor period (sim time) that, when no command has been published for more
than a period and a half because no sample arrived (the sensing pipeline
stalled on a busy machine: 100 ms and more were measured), computes a command
from the newest sample it has, for the tick ``now``, as the in-process loop
does at every tick; the predictive controller then predicts over the longer
horizon.  Without it the hand held one torque for the whole stall and the pen
was lost after stalls of 80-200 ms that the same controller rides out when it
keeps ticking (docs/model.md, "Stalls" [A-control-clock]).  It bridges at
most ``bridge_max_age`` of sensing silence (then the hand holds); counted in
``logs/pen_controller.timing.json`` as ``commands_bridged``.

Live-tunable parameters (``ros2 param set /pen_controller reference.frequency 12.0``):
the reference, K_T, D_T and the grasp gains; a change rebuilds the controller
core (its held command restarts).  Every other parameter is read at start-up.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable

from rcl_interfaces.msg import ParameterDescriptor

from pen_common.core import jit_warmup
from pen_common.core.argv_params import choice_from_argv
from pen_common.core.schema import CONTROLLER_KINDS, live_keys
from pen_common.ros import graph
from pen_common.ros.command_msgs import CommandMessages, ReferenceMessage
from pen_common.ros.estimate_msgs import estimate_from_messages
from pen_common.ros.node_shell import ShellNode
from pen_common.ros.perception_msgs import perception_from_messages
from pen_common.ros.spin import spin
from pen_controller_node.core.control_clock import bridge_due
from pen_controller_node.core.select import changed_live, make_controller

__all__ = ["ControllerNode", "LIVE", "kernels_for", "main"]

#: ``bridge_max_age`` default: take pen_controller.predictive.max_horizon from the configuration
#: (the longest prediction the delay-tolerant controller makes) [A-control-clock]
BRIDGE_FROM_CONFIG = -1.0

#: the parameters a running controller accepts (declared ``live=True`` in pen_common.core.sections)
LIVE = live_keys(graph.SECTION[graph.CONTROLLER])


class ControllerNode(ShellNode):
    """The ``pen_controller`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        extra = {
            "clock_mode": (
                "lockstep",
                ParameterDescriptor(
                    description="lockstep: the control tick is the count of perceived samples times T_s; realtime: "
                    "the node's clock (sim time); allowed: lockstep or realtime",
                    read_only=True,
                ),
            ),
            "bridge_max_age": (
                BRIDGE_FROM_CONFIG,
                ParameterDescriptor(
                    description="s, realtime only: the longest sensing silence the control clock bridges with "
                    "commands from the newest sample (0: none, answer samples only; -1, the default: "
                    "pen_controller.predictive.max_horizon); allowed: >= 0 or -1",
                    read_only=True,
                ),
            ),
        }
        super().__init__(graph.CONTROLLER, live=LIVE, extra=extra, **kwargs)
        if self.cfg.controller.manipulation.rate == "continuous":
            # commands cross a topic once per sample: the graph cannot re-evaluate eq 5.10 per physics step
            self._die(
                "parameter 'manipulation.rate' = 'continuous': the node graph evaluates the controller once per "
                "sensor sample (its commands cross a topic); allowed here: sampled (continuous runs in process only)"
            )
        self.mode = self.get_parameter("clock_mode").value
        if self.mode not in ("lockstep", "realtime"):
            self._die(f"parameter 'clock_mode' = {self.mode!r}: allowed: lockstep or realtime")
        self.period_ns = int(round(self.cfg.world.timing.sensor_period * 1e9))
        bridge = self.get_parameter("bridge_max_age").value
        if bridge == BRIDGE_FROM_CONFIG:
            bridge = self.cfg.controller.predictive.max_horizon
        if not isinstance(bridge, int | float) or not math.isfinite(bridge) or bridge < 0:
            self._die(f"parameter 'bridge_max_age' = {bridge!r}: allowed: a number of seconds >= 0, or -1")
        self.bridge_max_age_ns = int(round(float(bridge) * 1e9))
        self.ticks = 0
        self.newest: tuple | None = None  # (perception, estimate) of the newest sample received
        self.last_command_ns: int | None = None  # the control tick of the last command published
        self.last_answered_ns: int | None = None  # ... of the last one that answered an arriving sample
        self.commands_bridged = 0
        if self.cfg.controller.kind == "predictive":
            # loaded before the start barrier unless kernels_for misread the command line; then here:
            # PredictiveController loads it anyway, this says so in the log if that is a compile
            from pen_controller_node.core import forward_model

            jit_warmup.warm_up(self.get_name(), (forward_model.warm_up,))
        self.controller = make_controller(self.cfg)
        self.messages = CommandMessages()
        self.reference_message = ReferenceMessage()
        self.make_publishers()
        self.pub = self.pubs[graph.COMMAND_TOPIC]
        self.pub_stamped = self.pubs[graph.STAMPED_COMMAND_TOPIC]
        self.pub_reference = self.pubs[graph.REFERENCE_TOPIC]
        self.n_perception = len(graph.PERCEPTION_INPUTS)
        self.subscribe_synced(graph.PERCEPTION_INPUTS + graph.ESTIMATE_INPUTS, self.on_sample)
        if self.mode == "realtime" and self.bridge_max_age_ns > 0:
            # the control clock: the node's clock is sim time (/clock), so it ticks with the hand
            self.create_timer(self.cfg.world.timing.sensor_period, self.on_control_tick)
        self.start_ready_announcements()

    def on_config_change(self, cfg) -> None:
        # the same controller going on: its state, and the reference's phase at the tick now
        self.controller = changed_live(self.controller, cfg, self.now_ns() * 1e-9)

    def refuse_live(self, changed: list[str]) -> str | None:
        unread = [k for k in changed if k not in getattr(self.controller, "LIVE", changed)]
        if not unread:
            return None
        return (
            f"parameter(s) {', '.join(unread)} are not read by the {self.controller.kind} controller "
            f"(pen_controller.kind: {self.controller.kind}); allowed live: {', '.join(self.controller.LIVE)}"
        )

    def now_ns(self) -> int:
        """The control tick of the sample being answered [ns] (see the module docstring)."""
        if self.mode == "lockstep":
            return self.ticks * self.period_ns
        return self.get_clock().now().nanoseconds

    def on_sample(self, row) -> None:
        n = self.n_perception
        perception = perception_from_messages(*row[:n])
        estimate = estimate_from_messages(*row[n:])
        if self.newest is None or perception.t_ns > self.newest[0].t_ns:
            self.newest = (perception, estimate)
        self.answer(perception, estimate, self.now_ns())
        self.ticks += 1

    def on_control_tick(self) -> None:
        """Real time: a command from the newest sample when no arriving sample was answered for
        1.5 periods (the module docstring's control clock)."""
        if self.newest is None:
            return
        now = self.now_ns()
        perception, estimate = self.newest
        due = bridge_due(
            now,
            last_answered_ns=self.last_answered_ns,
            last_command_ns=self.last_command_ns,
            newest_sample_ns=perception.t_ns,
            period_ns=self.period_ns,
            max_age_ns=self.bridge_max_age_ns,
        )
        if not due:
            return
        self.commands_bridged += 1
        self.timing.note(now, "commands_bridged", self.commands_bridged)
        self.answer(perception, estimate, now, noted=False)

    def answer(self, perception, estimate, now_ns: int, noted: bool = True) -> None:
        """Compute and publish the command for the tick ``now_ns`` from this sample."""
        command = self.controller.update(perception, estimate, now_ns)
        if noted:  # answering a sample; the stage timing joins the sample to its command
            self.last_answered_ns = now_ns
            self.timing.note(perception.t_ns, "command_stamp", command.t_ns)
            notes = getattr(self.controller, "notes", None)  # optional (select.Controller)
            for name, value in (notes() if notes is not None else {}).items():
                self.timing.note(perception.t_ns, name, value)
        self.last_command_ns = now_ns
        unstamped, stamped = self.messages.fill(command)
        self.pub.publish(unstamped)
        self.pub_stamped.publish(stamped)
        # the reference of the controller in use at this tick (a live change included), on the wire
        self.pub_reference.publish(self.reference_message.fill(now_ns, self.controller.reference(now_ns * 1e-9)))


def kernels_for(argv: list[str]) -> tuple[Callable[[], None], ...]:
    """The kernels to load before the start barrier: the predictive controller's forward model, unless
    the command line surely selects another ``kind`` (the study's controller uses no kernel; numba's
    import and the model's load, 1.2 s of CPU in a node started alone, 0.7-0.9 s in graph runs)."""
    kind = choice_from_argv(argv, graph.CONTROLLER, "kind")  # the remaps applied there, as rcl does
    if kind in CONTROLLER_KINDS and kind != "predictive":
        return ()
    from pen_controller_node.core import forward_model  # lazy: numba only when it is used

    return (forward_model.warm_up,)


def main(args=None) -> int:
    """``ros2 run pen_controller_node pen_controller``."""
    argv = sys.argv if args is None else args
    # the forward model loaded (or compiled, announced) before the barrier, when it will be used
    return spin(ControllerNode, args, warm_up=kernels_for(argv), name=graph.CONTROLLER)


if __name__ == "__main__":
    sys.exit(main())
