"""What a node accepts from the wire (issue 11, item 1): the checks of pen_common.core.validate, the
per-topic checks of pen_common.ros.inbound, and the hand's effort limit in the plant."""

from __future__ import annotations

import math

import pytest

from pen_common.core.params import load_config
from pen_common.core.records import JOINT_NAMES, Command
from pen_common.core.validate import FUTURE_SLACK_NS, InvalidMessage, Rejections, check_efforts, check_stamp

CFG = load_config()
LIMITS = (CFG.sim.hand.effort_limit.wrist, CFG.sim.hand.effort_limit.finger, CFG.sim.hand.effort_limit.finger)


@pytest.mark.parametrize(
    "efforts, names, needle",
    [
        ([], (), "got 0"),
        ([0.0, 0.0], (), "got 2"),
        ([0.0] * 5, (), "got 5"),
        ([math.nan, 0.0, 0.0], (), "non-finite effort nan for wrist_joint"),
        ([0.0, math.inf, 0.0], (), "non-finite effort inf for upper_finger_joint"),
        ([1e12, 0.0, 0.0], (), "beyond the hand's limit"),
        ([0.0, 0.0, -1e12], (), "lower_finger_joint beyond"),
        ([0.0, 0.0, 0.0], ("a", "b", "c"), "names joints"),
    ],
)
def test_a_bad_command_is_refused_with_the_reason(efforts, names, needle):
    with pytest.raises(InvalidMessage, match=needle):
        check_efforts(efforts, LIMITS, names)


def test_a_good_command_passes_unchanged():
    assert check_efforts([1e-3, -0.5, 0.25], LIMITS, JOINT_NAMES) == (1e-3, -0.5, 0.25)
    assert check_efforts([1e12, 0.0, 0.0]) == (1e12, 0.0, 0.0)  # no limit given: shape and finiteness only


def test_stamps_are_checked():
    assert check_stamp(1, 5) == 1_000_000_005
    for sec, nsec in ((-1, 0), (0, 1_000_000_000), (0, -1)):
        with pytest.raises(InvalidMessage, match="invalid stamp"):
            check_stamp(sec, nsec)
    assert check_stamp(1, 0, now_ns=0) == 1_000_000_000  # within the slack of a lagging clock
    with pytest.raises(InvalidMessage, match="ahead of the clock"):
        check_stamp(999, 0, now_ns=5 * 10**9)
    assert FUTURE_SLACK_NS >= 100 * int(CFG.get("timing.sensor_period") * 1e9)  # 100 samples of /clock lag


def test_refusals_are_counted_always_and_warned_at_most_once_a_second():
    r = Rejections()
    texts = [r.note("/t", "bad", "", now_s=0.001 * i) for i in range(500)]  # 0.5 s of a flood
    assert r.counts["/t"] == 500 and sum(t is not None for t in texts) == 1
    later = r.note("/t", "bad", "", now_s=1.5)
    assert later is not None and "499 more since the last warning" in later
    assert r.note("/u", "other", "", now_s=1.5) is not None  # per topic
    assert r.total == 502


def test_refusals_told_in_bulk_count_as_many_as_one_by_one():
    # a known stranger's flood is counted by the taking thread and told in batches (identified.Skipped)
    one, bulk = Rejections(), Rejections()
    for i in range(300):
        one.note("/t", "bad", "s", now_s=0.01 * i)
    first = bulk.note("/t", "bad", "s", now_s=0.0, n=100)
    assert first is not None and "99 more since the last warning" in first  # the batch's others, said
    assert bulk.note("/t", "bad", "s", now_s=0.5, n=100) is None
    later = bulk.note("/t", "bad", "s", now_s=1.2, n=100)
    assert later is not None and "199 more since the last warning" in later
    assert bulk.counts == one.counts == {"/t": 300}


def test_the_per_topic_checks_accept_what_the_nodes_publish_and_refuse_the_rest():
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    from pen_common.ros import graph
    from pen_common.ros.inbound import check_input

    w = WrenchStamped()
    w.wrench.force.x = math.nan  # a contact not felt: NaN by the interface's convention
    assert check_input("/fingertip/upper/wrench", w, 0) == 0
    w.wrench.force.y = math.inf
    with pytest.raises(InvalidMessage, match="non-finite"):
        check_input("/fingertip/upper/wrench", w, 0)
    j = JointState(name=list(JOINT_NAMES), position=[0.0] * 3, velocity=[0.0] * 3, effort=[0.0] * 3)
    assert check_input("/joint_states", j, 0) == 0
    j.position = [0.0, 0.0]
    with pytest.raises(InvalidMessage, match="3 values per field"):
        check_input("/joint_states", j, 0)
    t = JointState(name=list(graph.CONTACT_JOINTS), position=[math.nan] * 2, velocity=[math.nan] * 2, effort=[0.0] * 2)
    assert check_input("/tactile/contacts", t, 0) == 0
    # a felt contact (α̂ finite) is felt whole: a NaN rate or force would make the estimate NaN for good
    for field in ("velocity", "effort"):
        felt = JointState(name=list(graph.CONTACT_JOINTS), position=[0.1, math.nan], velocity=[0.0, math.nan])
        felt.effort = [1.0, math.nan]
        assert check_input("/tactile/contacts", felt, 0) == 0
        getattr(felt, field)[0] = math.nan
        with pytest.raises(InvalidMessage, match=f"upper_fingertip_contact: felt .* {field}"):
            check_input("/tactile/contacts", felt, 0)
    t.header.stamp.sec = 999
    with pytest.raises(InvalidMessage, match="ahead of the clock"):
        check_input("/tactile/contacts", t, 10**9)


def test_the_stamped_command_decoder_applies_the_limit():
    from sensor_msgs.msg import JointState

    from pen_common.ros.command_msgs import command_from_message, command_from_stamped

    msg = JointState(name=list(JOINT_NAMES), effort=[0.0, 20000.0, 0.0])
    with pytest.raises(InvalidMessage, match="beyond the hand's limit"):
        command_from_stamped(msg, LIMITS)
    assert command_from_stamped(msg).finger_upper_force == 20000.0

    class Array:
        data = [0.0, 1.0]

    with pytest.raises(InvalidMessage, match="got 2"):
        command_from_message(Array())


def test_the_plant_refuses_a_bad_command_and_holds_the_last_good_one():
    from pen_sim_node.core.plant import Plant

    plant = Plant(CFG)
    good = Command(1e-3, -0.2, -0.2, 0)
    plant.set_command(good)
    plant.advance(plant.steps_per_sample)
    for bad in (Command(math.nan, 0.0, 0.0, 10), Command(0.0, 1e12, 0.0, 10), Command(-1e3, 0.0, 0.0, 10)):
        plant.set_command(bad)
        assert plant.applied_command.as_list() == good.as_list()
    assert plant.commands_refused == 3
    plant.advance(plant.steps_per_sample)
    assert all(math.isfinite(v) for v in (plant.truth().pen_angle, plant.truth().wrist_angle))


def test_the_limit_never_binds_the_repository_s_controller():
    """The limit refuses garbage; it must not change a run (the study's K_T = 10, losing the pen, included)."""
    import numpy as np

    from pen_hand.core import inprocess

    for overrides, duration in (({}, 2.0), ({"manipulation.stiffness": 10.0, "manipulation.damping": 0.0}, 2.0)):
        traj = inprocess.run(load_config(overrides=overrides), duration=duration, record_rate_hz=None)
        c = traj.command
        assert (
            np.nanmax(np.abs(c["wrist_torque"])) < LIMITS[0]
            and np.nanmax(np.abs(np.r_[c["finger_upper_force"], c["finger_lower_force"]])) < LIMITS[1]
        ), overrides


def test_the_estimate_topics_are_read_only_as_the_estimator_writes_them():
    # what the controller reads of each sample's estimate (estimate_msgs.estimate_from_messages): a status
    # without its entry, a key, a flag or a number raised in the controller's callback and ended the node
    from pen_common.core.records import Estimate
    from pen_common.ros import graph
    from pen_common.ros.estimate_msgs import EstimateMessages, estimate_from_messages
    from pen_common.ros.inbound import check_input

    def fresh(**kw):
        e = dict(t_ns=10**7, detected=True, position_reliable=True, x=0.01, y=-0.02, angle=0.3, vx=0.0, vy=0.0)
        e |= dict(rate=1.0, accel=math.nan, s_upper=0.001, s_lower=-0.001) | kw
        return EstimateMessages().fill(Estimate(**e))

    for msgs in (fresh(), fresh(detected=False, x=math.nan, y=math.nan, vx=math.nan)):  # NaN: not known yet
        for topic in graph.ESTIMATE_INPUTS:
            assert check_input(topic, msgs[topic], 10**9) == 10**7
        estimate_from_messages(*(msgs[t] for t in graph.ESTIMATE_INPUTS))
    status = "/pen/estimate_status"

    def bad(topic, change, words):
        msgs = fresh()
        change(msgs)
        with pytest.raises(InvalidMessage, match=words):
            check_input(topic, msgs[topic], 0)

    def entry(msgs):
        return msgs[status].status[0]

    pose, twist = "/pen/pose_estimate", "/pen/twist_estimate"
    bad(status, lambda m: setattr(m[status], "status", []), f"{status} has no status entry")
    bad(status, lambda m: setattr(entry(m), "values", entry(m).values[1:]), rf"{status} lacks the keys \['detected'\]")
    bad(status, lambda m: setattr(entry(m).values[0], "value", "yes"), f"{status} detected = 'yes'")
    bad(status, lambda m: setattr(entry(m).values[3], "value", "abc"), f"{status} s_upper = 'abc'")
    bad(status, lambda m: setattr(entry(m).values[2], "value", "inf"), f"{status} angular_acceleration = 'inf'")
    bad(pose, lambda m: setattr(m[pose].pose.position, "x", math.inf), f"{pose} has a non-finite value")
    bad(twist, lambda m: setattr(m[twist].twist.angular, "z", -math.inf), f"{twist} has a non-finite value")
