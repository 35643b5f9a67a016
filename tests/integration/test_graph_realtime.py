"""The real-time node graph, inspected live from this process over DDS (as ``ros2`` would).

One run, paced by the wall clock; while it runs this test joins its
ROS_DOMAIN_ID, looks at the graph (nodes, who subscribes to what, QoS), talks
to the parameter services (get, describe, refused sets), and stalls the
controller process for a moment to see the hand hold the last command.
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import time

import pytest

from pen_common.core.params import load_config

from .conftest import GraphRun, PacingMonitor, alive, call_service, forcible_domain, probe_context

# exclusive: its pacing checks skip when another test shares the machine (tests/conftest.py)
pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.exclusive]

DURATION = 8.0  # s on the reference machine; longer where the graph starts slower (the probe must fit in the run)
STALL_S = 0.15
#: T_s of the run (config/pen_hand.yaml's timing.sensor_period; the run is the default's) [s]
SENSOR_PERIOD_S = load_config().world.timing.sensor_period


@pytest.fixture(scope="module")
def realtime(tmp_path_factory, budget):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    out = tmp_path_factory.mktemp("graph") / "rt"
    duration = round(DURATION * budget.scale, 2)
    # the probe's DDS participant exists before the graph's: a participant that joins a
    # running graph is discovered only at Fast DDS's next periodic announcement (~3 s)
    domain = forcible_domain()  # free; the run, forced onto it, takes its lock (a held one is refused)
    live = {}
    run = None
    try:
        with probe_context(domain) as ctx:
            node = rclpy.create_node("graph_probe", context=ctx)
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            node.executor_spin = lambda t: executor.spin_once(timeout_sec=t)
            # the clients exist before the servers do: their endpoints are matched while the graph starts
            clients = _clients(node)
            run = GraphRun(
                "--realtime",
                "--duration",
                str(duration),
                "--out",
                str(out),
                # the probe is there before the graph, as a ros2 CLI would be: allowed (issue 11, item 3)
                env={"PEN_HAND_DOMAIN_ID": str(domain), "PEN_HAND_ALLOW_FOREIGN": "1"},
            )
            assert run.domain_id(budget.connect()) == domain
            run.wait_for("graph connected", timeout=budget.connect())
            t_connected = time.monotonic()
            with PacingMonitor() as machine:
                live.update(_probe(node, clients, run, budget))
                live["probe_s"] = time.monotonic() - t_connected
                node.destroy_node()
                code = run.wait(timeout=budget.run(duration, realtime=True))
    finally:
        if run is not None:
            run.kill()
    return {
        "code": code,
        "out": out,
        "run": run,
        "live": live,
        "machine": machine.verdict(),
        "duration": duration,
        "summary": json.loads((out / "summary.json").read_text()),
    }


def _rows(out, node: str) -> list:
    return json.loads((out / "logs" / f"{node}.timing.json").read_text())["rows"]


def _completed(out, node: str) -> set:
    """The stamps ``node`` published a sample for (its timing log's ``out``)."""
    return {stamp for stamp, marks in _rows(out, node) if "out" in marks}


def _superseded(out, node: str) -> set:
    """The stamps ``node`` dropped unfinished (``superseded``: a newer sample completed first, or more newer
    partial ones were pending than it keeps) and never completed (its timing log)."""
    return {stamp for stamp, marks in _rows(out, node) if "superseded" in marks and "out" not in marks}


def _needs_real_time(realtime):
    """This test measures real time: skip (saying why) where the machine did not give it during the run."""
    if realtime["machine"]:
        pytest.skip(realtime["machine"])


def _clients(node) -> dict:
    """The parameter services' clients the probe uses, as `ros2 param get/describe/set` make them."""
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

    return {
        "get": node.create_client(GetParameters, "/pen_controller/get_parameters"),
        "describe": node.create_client(DescribeParameters, "/pen_sim/describe_parameters"),
        "set": node.create_client(SetParameters, "/pen_controller/set_parameters"),
        "set_sim": node.create_client(SetParameters, "/pen_sim/set_parameters"),
    }


def _probe(node, clients, run, budget) -> dict:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

    found = {}
    timeout = budget.probe(5.0)
    deadline = time.monotonic() + timeout
    wanted = {"pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand"}

    def subscriptions(name: str, names: set) -> list:
        try:
            return sorted(t for t, _ in node.get_subscriber_names_and_types_by_node(name, "/")) if name in names else []
        except Exception:  # the node left between the two questions (the run ended): nothing seen this time
            return []

    def look() -> dict:
        names = set(node.get_node_names())
        return {
            "nodes": names,
            "subs": {n: subscriptions(n, names) for n in ("pen_sensors", "pen_estimator", "pen_controller")},
            "command_publishers": node.get_publishers_info_by_topic("/hand_effort_controller/commands"),
            "sim_truth_subscribers": {
                info.node_name
                for t, _ in node.get_topic_names_and_types()
                if t.startswith("/sim/")
                for info in node.get_subscriptions_info_by_topic(t)
            },
        }

    def complete(seen: dict) -> bool:
        # node names can be known before all of their endpoints are: look until everything is there
        return (
            wanted <= seen["nodes"]
            and all(seen["subs"].values())
            and {"/joint_states", "/pen/pose_estimate"} <= set(seen["subs"]["pen_controller"])
            and seen["command_publishers"]
            and {"pen_sensors", "pen_hand"} <= seen["sim_truth_subscribers"]
        )

    seen = look()
    while not complete(seen) and time.monotonic() < deadline:
        node.executor_spin(0.05)
        seen = look()
    found.update(seen)

    # parameters, as `ros2 param get/describe/set` do it
    def call(client, request):
        return call_service(node.executor_spin, clients[client], request, timeout)

    found["frequency"] = call("get", GetParameters.Request(names=["reference.frequency"])).values[0].double_value
    found["stiffness_descriptor"] = call(
        "describe", DescribeParameters.Request(names=["contact.stiffness"])
    ).descriptors[0]

    def set_double(name, value):
        p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        return call("set", SetParameters.Request(parameters=[p])).results[0]

    found["set_negative_gain"] = set_double("grasp.gain", -5.0)
    found["set_nan_amplitude"] = set_double("reference.amplitude", float("nan"))
    found["set_frozen"] = set_double("pen.mass", 0.005)
    found["set_live_same"] = set_double("reference.amplitude", 0.7)
    # the real-time run's controller is the predictive one: the study's gains are not its own (accepted, they
    # reset its state and did nothing else); a change of ω goes on from the running controller, logged
    found["set_unread_gain"] = set_double("manipulation.stiffness", 0.5)
    found["set_frequency"] = set_double("reference.frequency", 19.05)
    # a start-up-only parameter is read-only: ROS refuses the set before any rule is looked at
    p = Parameter(name="contact.stiffness", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.0))
    found["set_zero_stiffness"] = call("set_sim", SetParameters.Request(parameters=[p])).results[0]

    # stall the controller: the hand keeps stepping in real time and holds the last command.  Last, as a
    # stall may cost the pen and end the run; on a machine so slow that the run is over, say so
    pid = run.pids()["pen_controller"]
    try:
        os.kill(pid, signal.SIGSTOP)
        time.sleep(STALL_S)
        os.kill(pid, signal.SIGCONT)
        found["stalled"] = True
    except ProcessLookupError:
        found["stalled"] = False
    return found


def test_realtime_run_is_paced_by_the_wall_clock(realtime):
    assert realtime["code"] == 0, realtime["run"].output
    s = realtime["summary"]
    assert s["mode"] == "realtime"
    assert not any(alive(pid) for pid in realtime["run"].pids().values())
    _needs_real_time(realtime)
    # the stall below may cost the pen (a held wrist torque swings it): then the run ends early
    n = s["samples_simulated"]
    assert n == int(round(realtime["duration"] / SENSOR_PERIOD_S)) or s["pen_lost"], s
    counts, lost = s["message_counts"], s["recorder_dropped"]
    assert counts["/clock"] + lost.get("/clock", 0) == n, (counts["/clock"], lost, n)  # all in the bag or counted
    # each reached the sensing as a sample of its own, or was superseded there (a stage behind after a stall drops
    # a late partial sample: pen_common.ros.sync.StampSync), marked in its timing log; and so on at the
    # estimator.  By the nodes' own logs, not the bag's counts (the recorder may drop, counted above; a
    # delayed channel's re-delivery would count twice there).  Once, before the marks, 19 went missing after
    # pen_sensors' publish blocked 0.24 s: docs/model.md, Stalls
    done = {node: _completed(realtime["out"], node) for node in ("pen_sim", "pen_sensors", "pen_estimator")}
    assert len(done["pen_sim"]) == n, (len(done["pen_sim"]), n)
    gone = done["pen_sim"] - done["pen_sensors"] - _superseded(realtime["out"], "pen_sensors")
    assert not gone, sorted(gone)
    gone = done["pen_sensors"] - done["pen_estimator"] - _superseded(realtime["out"], "pen_estimator")
    assert not gone, sorted(gone)
    stages = ("pen_sensors", "pen_estimator", "pen_controller")
    assert s["superseded"] == {"pen_sim": 0} | {node: len(_superseded(realtime["out"], node)) for node in stages}
    if not lost and not any(_superseded(realtime["out"], node) for node in stages):
        assert s["samples"] == n, (s["samples"], n)  # nothing dropped anywhere: the bag rebuilds every sample
    # real time: pen_sim publishes its samples at the wall clock's pace (lockstep is ~3x faster), read
    # from its own timing log.  Not from the summary's wall_s, which ends at the last command the recorder
    # heard: a controller catching up after the stall adds its lag to that, and a run that lost the pen a
    # second in (seen in CI, 2026-12-23: 1.23 s for 0.90 s simulated) is all lag and no pace
    rows = json.loads((realtime["out"] / "logs" / "pen_sim.timing.json").read_text())["rows"]
    out_ns = [marks["out"] for _, marks in rows if "out" in marks]
    assert len(out_ns) == n, (len(out_ns), n)
    simulated = (n - 1) * SENSOR_PERIOD_S
    paced = (max(out_ns) - min(out_ns)) * 1e-9
    assert paced > 0.95 * simulated, (paced, simulated)  # never ahead of the wall clock
    # one sample per 10 ms tick: the median interval, not the span's ratio.  A late tick is not made up
    # (docs/model.md, "Stalls"), so one stall weighs on the span by its whole length: in a run that lost the
    # pen a second in (2026-12-24, phase 2 alone: pen_sim's publish blocked 0.32 s in Fast DDS, GIL held)
    # the span was 1.27 s for 0.94 s simulated, while the median interval was 10.04 ms
    assert n >= 2, s  # the pen lost at once: no interval to judge
    period = statistics.median(b - a for a, b in zip(out_ns, out_ns[1:])) * 1e-9
    assert 0.9 * SENSOR_PERIOD_S < period < 1.15 * SENSOR_PERIOD_S, (period, paced, simulated)
    assert s["wall_s"] >= 0.95 * simulated, (s["wall_s"], simulated)


def test_a_stalled_controller_is_not_waited_for_its_last_command_is_held(realtime):
    _needs_real_time(realtime)
    if not realtime["live"]["stalled"]:
        pytest.skip(f"the probe took {realtime['live']['probe_s']:.1f} s: the controller had ended before the stall")
    s = realtime["summary"]
    assert realtime["live"]["probe_s"] < realtime["duration"] - 0.5, "the stall must happen during the run"
    stalled_periods = int(STALL_S / SENSOR_PERIOD_S)
    assert s["commands_held"] >= stalled_periods - 2, s["commands_held"]
    # the held periods are those of the stall: the run was still on when it began
    assert s["samples"] * SENSOR_PERIOD_S > realtime["live"]["probe_s"] - STALL_S, (
        s["samples"],
        realtime["live"]["probe_s"],
    )


def test_live_graph_has_the_five_nodes(realtime):
    assert {"pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand"} <= realtime["live"]["nodes"]


def test_live_graph_estimator_and_controller_do_not_subscribe_to_ground_truth(realtime):
    live = realtime["live"]
    for node in ("pen_estimator", "pen_controller"):
        assert live["subs"][node], node
        assert not [t for t in live["subs"][node] if t.startswith("/sim")], live["subs"][node]
    assert "/joint_states" in live["subs"]["pen_controller"]
    assert "/pen/pose_estimate" in live["subs"]["pen_controller"]
    # who does read /sim/...: the sensor layer and the recorder, nobody else
    assert live["sim_truth_subscribers"] == {"pen_sensors", "pen_hand"}


def test_commands_are_reliable_float64_multi_array(realtime):
    from rclpy.qos import ReliabilityPolicy

    pubs = realtime["live"]["command_publishers"]
    assert [p.node_name for p in pubs] == ["pen_controller"]
    assert pubs[0].topic_type == "std_msgs/msg/Float64MultiArray"
    assert pubs[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE


def test_parameters_are_declared_with_ranges_and_bad_sets_are_refused(realtime):
    live = realtime["live"]
    assert live["frequency"] == 19.0
    d = live["stiffness_descriptor"]
    assert "N/m^a" in d.description and d.floating_point_range[0].from_value == 0.0
    neg = live["set_negative_gain"]
    assert not neg.successful and "grasp.gain" in neg.reason
    nan = live["set_nan_amplitude"]
    assert not nan.successful and "reference.amplitude" in nan.reason
    frozen = live["set_frozen"]
    assert not frozen.successful and "read-only" in frozen.reason and "pen.mass" in frozen.reason
    assert live["set_live_same"].successful
    unread = live["set_unread_gain"]
    assert not unread.successful and "not read by the predictive controller" in unread.reason, unread.reason
    assert live["set_frequency"].successful, live["set_frequency"].reason
    log = (realtime["out"] / "logs" / "pen_controller.log").read_text(errors="replace")
    assert "live change at t = " in log and "reference.frequency = 19.05" in log, log[-2000:]
    assert "live change refused: parameter(s) manipulation.stiffness are not read" in log, log[-2000:]
    # summary.json lists the accepted change, read back from the bag's /parameter_events, at its sim time
    changes = realtime["summary"]["live_changes"]
    frequency = [c for c in changes if c["name"] == "reference.frequency"]
    assert len(frequency) == 1 and frequency[0]["value"] == 19.05, changes
    assert frequency[0]["node"] == "/pen_controller" and 0.0 < frequency[0]["t_s"] <= realtime["duration"], changes
    assert not [c for c in changes if c["name"] == "manipulation.stiffness"], changes  # refused: not listed
    assert not [c for c in changes if c["name"] == "reference.amplitude"], changes  # set to the value it held
    assert d.read_only and "start-up" in d.additional_constraints
    zero = live["set_zero_stiffness"]
    assert not zero.successful and "contact.stiffness" in zero.reason and "read-only" in zero.reason, zero.reason
