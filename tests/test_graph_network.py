"""Where a graph run may talk (issue 11), without a ROS graph: the environment of
``--network localhost|subnet``, the run's Fast DDS profile, and the removal of
the shared-memory files a killed node leaves (only the run's own, only dead)."""

from __future__ import annotations

import fcntl
import os
import xml.etree.ElementTree as ET

import pytest

from pen_hand.ros import domain, shm

NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


def test_localhost_drops_what_would_open_the_graph(tmp_path):
    profile = domain.write_loopback_profile(tmp_path)
    base = {
        "ROS_STATIC_PEERS": "192.0.2.7",
        "ROS_DISCOVERY_SERVER": "192.0.2.7:11811",
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "FASTRTPS_DEFAULT_PROFILES_FILE": "/somewhere/open.xml",
        "KEEP": "x",
    }
    env = domain.graph_environment(3, base, profile=profile)
    assert "ROS_STATIC_PEERS" not in env and "ROS_DISCOVERY_SERVER" not in env
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == env["FASTDDS_DEFAULT_PROFILES_FILE"] == str(profile)
    # rmw_fastrtps leaves the profile alone only with SYSTEM_DEFAULT (LOCALHOST adds an any-address locator)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert env["SKIP_DEFAULT_XML_FILE"] == "1" and env["KEEP"] == "x"
    assert domain.dropped_settings("localhost", base) == [
        "ROS_STATIC_PEERS",
        "ROS_DISCOVERY_SERVER",
        "FASTRTPS_DEFAULT_PROFILES_FILE",
    ]


def test_subnet_is_the_opt_in_and_keeps_the_user_s_settings():
    base = {"ROS_STATIC_PEERS": "192.0.2.7", "ROS_LOCALHOST_ONLY": "1"}
    env = domain.graph_environment(3, base, network="subnet")
    assert env["ROS_STATIC_PEERS"] == "192.0.2.7" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in env and "ROS_LOCALHOST_ONLY" not in env
    assert domain.dropped_settings("subnet", base) == []
    with pytest.raises(ValueError, match="allowed: localhost, subnet"):
        domain.graph_environment(3, base, network="everywhere")


def test_the_profile_binds_loopback_and_shared_memory_only(tmp_path):
    root = ET.parse(domain.write_loopback_profile(tmp_path)).getroot()
    descriptors = {d.findtext(f"{NS}transport_id"): d for d in root.iter(f"{NS}transport_descriptor")}
    assert sorted(d.findtext(f"{NS}type") for d in descriptors.values()) == ["SHM", "UDPv4"]
    (udp,) = (d for d in descriptors.values() if d.findtext(f"{NS}type") == "UDPv4")
    assert [a.text for a in udp.iter(f"{NS}address")] == ["127.0.0.1"]
    assert int(udp.findtext(f"{NS}maxInitialPeersRange")) == domain.LOOPBACK_PARTICIPANTS
    (participant,) = root.iter(f"{NS}participant")
    assert participant.get("is_default_profile") == "true"
    rtps = participant.find(f"{NS}rtps")
    assert rtps.findtext(f"{NS}useBuiltinTransports") == "false"
    assert sorted(t.text for t in rtps.find(f"{NS}userTransports")) == sorted(descriptors)
    builtin = rtps.find(f"{NS}builtin")
    for kind in ("metatrafficUnicastLocatorList", "initialPeersList"):
        assert [a.text for a in builtin.find(f"{NS}{kind}").iter(f"{NS}address")] == ["127.0.0.1"], kind
    # every writer's heartbeat: a sample lost in a full shared-memory port is sent again within it
    (writer,) = root.iter(f"{NS}data_writer")
    assert writer.get("is_default_profile") == "true"
    period = writer.find(f"{NS}times/{NS}heartbeatPeriod")
    seconds = int(period.findtext(f"{NS}sec")) + int(period.findtext(f"{NS}nanosec")) * 1e-9
    assert seconds == pytest.approx(domain.HEARTBEAT_PERIOD_S) and seconds <= 0.1


def _port(d, n):
    for name in (f"fastrtps_port{n}", f"fastrtps_port{n}_el", f"sem.fastrtps_port{n}_mutex"):
        (d / name).write_bytes(b"x")


def test_only_the_run_s_dead_files_are_removed(tmp_path):
    _port(tmp_path, 7410)  # the run's, its owner dead (lock free): removed with its semaphore
    _port(tmp_path, 7412)  # the run's number, but a live process holds the lock now: kept
    _port(tmp_path, 7414)  # not noted as the run's: never touched
    (tmp_path / "fastrtps_0123456789abcdef").write_bytes(b"x")  # the run's dead segment
    (tmp_path / "fastrtps_0123456789abcdef_el").write_bytes(b"")
    (tmp_path / "fastrtps_fedcba9876543210").write_bytes(b"x")  # a segment without its lock file: kept
    holder = os.open(tmp_path / "fastrtps_port7412_el", os.O_RDONLY)
    fcntl.flock(holder, fcntl.LOCK_EX)
    try:
        # the run's nodes held these locks while they lived
        assert shm.owned_by(os.getpid(), tmp_path) == {"fastrtps_port7412"}
        removed = shm.remove_dead(
            {"fastrtps_port7410", "fastrtps_port7412", "fastrtps_0123456789abcdef", "fastrtps_fedcba9876543210"},
            tmp_path,
        )
    finally:
        os.close(holder)
    assert sorted(removed) == sorted(
        [
            "fastrtps_port7410",
            "fastrtps_port7410_el",
            "sem.fastrtps_port7410_mutex",
            "fastrtps_0123456789abcdef",
            "fastrtps_0123456789abcdef_el",
        ]
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [
            "fastrtps_port7412",
            "fastrtps_port7412_el",
            "sem.fastrtps_port7412_mutex",
            "fastrtps_port7414",
            "fastrtps_port7414_el",
            "sem.fastrtps_port7414_mutex",
            "fastrtps_fedcba9876543210",
        ]
    )


def test_a_name_that_is_not_fast_dds_s_is_never_removed(tmp_path):
    (tmp_path / "precious").write_bytes(b"x")
    (tmp_path / "precious_el").write_bytes(b"")
    assert shm.remove_dead({"precious", "../precious"}, tmp_path) == []
    assert (tmp_path / "precious").exists()
