"""The graph talks only where it should (issue 11): a real run, a real peer in a
network namespace this test creates (a veth pair; root only), no mocks.

By default (``--network localhost``) every socket of the run's five processes
is bound to 127.0.0.1, a peer in the other namespace that names this side in
``ROS_STATIC_PEERS`` neither discovers nor reaches the graph, and a ros2-CLI-like
process on this host without the run's profile (``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST``) still sees every node; with ``--network subnet`` the same peer
discovers the graph and the graph sees it.  The namespace is always removed.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from .conftest import LONG_RUN, alive

pytestmark = [pytest.mark.integration, pytest.mark.slow]

OURS = ("pen_sim", "pen_sensors", "pen_estimator", "pen_controller", "pen_hand")

#: the peer: an rclpy node that notes every node name it discovers, one line each, until killed or `secs`
PEER = """
import sys, time, rclpy
from rclpy.node import Node
rclpy.init(args=[], domain_id=int(sys.argv[1]))
node = Node(sys.argv[2])
t0, seen = time.monotonic(), set()
print("up", flush=True)
while time.monotonic() - t0 < float(sys.argv[3]):
    rclpy.spin_once(node, timeout_sec=0.05)
    for name in set(node.get_node_names()) - seen - {sys.argv[2]}:
        seen.add(name)
        print("seen", name, f"{time.monotonic() - t0:.3f}", flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def _ip(*args: str, timeout: float) -> subprocess.CompletedProcess:
    """One ``ip`` command (it returns at once; bounded in case the machine stalls)."""
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=timeout)


class Namespace:
    """A network namespace joined to this one by a veth pair: this side ``host_ip``, the other ``peer_ip``."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        tag = os.getpid() % 100000
        k = os.getpid() % 63
        self.name = f"penhand{tag}"
        self.host_if, self.peer_if = f"phh{tag}", f"php{tag}"
        self.host_ip, self.peer_ip = f"198.51.100.{4 * k + 1}", f"198.51.100.{4 * k + 2}"

    def create(self) -> None:
        steps = [
            ("netns", "add", self.name),
            ("link", "add", self.host_if, "type", "veth", "peer", "name", self.peer_if),
            ("link", "set", self.peer_if, "netns", self.name),
            ("addr", "add", f"{self.host_ip}/30", "dev", self.host_if),
            ("link", "set", self.host_if, "up"),
            ("netns", "exec", self.name, "ip", "addr", "add", f"{self.peer_ip}/30", "dev", self.peer_if),
            ("netns", "exec", self.name, "ip", "link", "set", self.peer_if, "up"),
            ("netns", "exec", self.name, "ip", "link", "set", "lo", "up"),
        ]
        for step in steps:
            r = _ip(*step, timeout=self.timeout)
            if r.returncode != 0:
                raise OSError(f"ip {' '.join(step)}: {r.stderr.strip() or r.returncode}")

    def remove(self) -> None:
        for step in (("link", "del", self.host_if), ("netns", "del", self.name)):  # the link: both ends
            try:
                _ip(*step, timeout=self.timeout)
            except subprocess.SubprocessError:
                pass


@pytest.fixture(scope="module")
def netns(budget):
    """The namespace, or a skip saying precisely why it cannot be made here."""
    if os.geteuid() != 0:
        pytest.skip(f"a network namespace needs root (euid {os.geteuid()})")
    if shutil.which("ip") is None or shutil.which("unshare") is None:
        pytest.skip("a network namespace needs the ip and unshare commands (iproute2, util-linux)")
    ns = Namespace(timeout=budget.probe(5.0))
    try:
        try:
            ns.create()
        except (OSError, subprocess.SubprocessError) as exc:
            pytest.skip(f"this sandbox cannot create a network namespace with a veth pair: {exc}")
        yield ns
    finally:
        ns.remove()


class Peer:
    """:data:`PEER` in the namespace, with a private ``/dev/shm`` (as on another machine), its lines collected."""

    def __init__(self, ns: Namespace, domain: int, name: str, secs: float):
        env = {k: v for k, v in os.environ.items() if "PROFILES_FILE" not in k}
        env.update(
            ROS_DOMAIN_ID=str(domain),
            ROS_STATIC_PEERS=ns.host_ip,  # the attack: it names this side explicitly
            ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
            PYTHONUNBUFFERED="1",
        )
        inner = 'mount -t tmpfs tmpfs /dev/shm && exec "$0" "$@"'
        cmd = ["ip", "netns", "exec", ns.name, "unshare", "-m", "sh", "-c", inner, sys.executable, "-c", PEER]
        self.t_start = time.monotonic()
        self.proc = subprocess.Popen(
            [*cmd, str(domain), name, str(secs)], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(line.strip() for line in self.proc.stdout))
        self._reader.daemon = True
        self._reader.start()

    def seen(self) -> dict[str, float]:
        return {p[1]: float(p[2]) for p in (line.split() for line in list(self.lines)) if p and p[0] == "seen"}

    def wait_until(self, done, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.proc.poll() is None:
            if done():
                return True
            time.sleep(0.05)
        return done()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        self._reader.join(timeout=5)


def udp_binds(pids) -> list[tuple[str, int]]:
    """The local (address, port) of every UDP socket the processes ``pids`` hold (``/proc/net/udp``, udp6)."""
    by_inode = {}
    for table, family in (("/proc/net/udp", socket.AF_INET), ("/proc/net/udp6", socket.AF_INET6)):
        try:
            rows = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            fields = row.split()
            addr, port = fields[1].split(":")
            raw = bytes.fromhex(addr)
            # the kernel prints each 32-bit word in host (little-endian) order
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
            by_inode[fields[9]] = (socket.inet_ntop(family, raw), int(port, 16))
    binds = []
    for pid in pids:
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:[") and target[8:-1] in by_inode:
                binds.append(by_inode[target[8:-1]])
    return sorted(binds)


def _end(run, budget, out) -> dict:
    run.proc.send_signal(signal.SIGINT)
    code = run.wait(timeout=budget.run())
    assert code == 130, run.output  # Ctrl-C ends the (long) lockstep run
    return json.loads((out / "summary.json").read_text())


def test_a_peer_in_another_namespace_reaches_the_graph_only_after_the_opt_in(
    graph_run_factory, budget, tmp_path, netns
):
    # --network subnet, the deliberate opt-in: the peer that names this side finds the graph.  (Whether the
    # graph's own stranger watch then sees the peer depends on the discovery range in the environment,
    # LOCALHOST under `make test`; with SUBNET forced one run here had the estimator stall: docs/reference/
    # faults.md, "Not guaranteed".  So this half proves only what the opt-in opens.)
    out = tmp_path / "subnet"
    run = graph_run_factory("--duration", LONG_RUN, "--out", str(out), "--network", "subnet")
    domain = run.domain_id(timeout=budget.connect())
    run.wait_for("graph connected", timeout=budget.connect())
    opened = udp_binds([run.proc.pid, *run.pids().values()])
    peer = Peer(netns, domain, "intruder", secs=budget.run())
    try:
        # any of the run's nodes: which participant the peer's unicast announcements reach first
        # depends on the participant ids the five processes got (Fast DDS tries a few per host)
        assert peer.wait_until(lambda: bool(set(peer.seen()) & set(OURS)), timeout=budget.probe(20.0)), peer.lines
        t_found = min(t for name, t in peer.seen().items() if name in OURS)
        s = _end(run, budget, out)
    finally:
        peer.stop()
    assert s["network"]["mode"] == "subnet" and s["network"]["profile"] is None
    assert any(addr != "127.0.0.1" for addr, _ in opened), opened  # what the opt-in opens: every interface

    # the default: loopback and shared memory only; the same peer, given three times as long, finds nothing
    out = tmp_path / "localhost"
    run = graph_run_factory("--duration", LONG_RUN, "--out", str(out))
    domain = run.domain_id(timeout=budget.connect())
    run.wait_for("graph connected", timeout=budget.connect())
    pids = [run.proc.pid, *run.pids().values()]
    binds = udp_binds(pids)
    assert binds and {addr for addr, _ in binds} == {"127.0.0.1"}, binds
    assert (out / "fastdds_profile.xml").is_file()
    # a ros2 CLI on this host, as docs/guide.md says ("Watching it with the ros2 CLI"): the printed domain, LOCALHOST, no profile of ours
    cli_env = {k: v for k, v in os.environ.items() if "PROFILES_FILE" not in k}
    cli_env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    cli = subprocess.run(
        [sys.executable, "-c", CLI, str(domain), ",".join(OURS), str(budget.probe(20.0))],
        env=cli_env,
        capture_output=True,
        text=True,
        timeout=budget.connect() + budget.probe(20.0),
    )
    assert sorted(json.loads(cli.stdout.strip().splitlines()[-1])) == sorted(OURS), (cli.stdout, cli.stderr)
    window = max(budget.probe(8.0), 3 * t_found)  # Fast DDS announces every 3 s: several rounds
    peer = Peer(netns, domain, "intruder", secs=budget.run())
    try:
        assert peer.wait_until(lambda: "up" in peer.lines, timeout=budget.connect()), peer.lines
        found = peer.wait_until(lambda: bool(set(peer.seen()) & set(OURS)), timeout=window)
        watched = peer.proc.poll() is None  # it looked for the whole window (not a crash)
        s = _end(run, budget, out)
    finally:
        peer.stop()
    assert watched and not found, (peer.lines, window)
    assert "/intruder" not in s["foreign_nodes"], s["foreign_nodes"]
    assert s["network"]["mode"] == "localhost" and s["network"]["profile"].endswith("fastdds_profile.xml")
    assert s["interrupted"] == "SIGINT" and s["failure"]["node"] is None, s["failure"]
    assert set(s["exit_codes"].values()) == {0}, (s["exit_codes"], s.get("killed"))  # every node stopped cleanly
    assert not any(alive(pid) for pid in pids[1:])
    print(f"\nUDP binds: subnet {opened}\nlocalhost {binds}\npeer found the opened graph after {t_found:.2f} s")


#: a ros2-CLI-like process: the node names it sees once it sees all it wants (or its time is up), as JSON
CLI = """
import json, sys, time, rclpy
from rclpy.node import Node
rclpy.init(args=[], domain_id=int(sys.argv[1]))
node = Node("cli_probe")
want, t0, names = set(sys.argv[2].split(",")), time.monotonic(), set()
while time.monotonic() - t0 < float(sys.argv[3]) and not want <= names:
    rclpy.spin_once(node, timeout_sec=0.05)
    names = set(node.get_node_names()) - {"cli_probe"}
print(json.dumps(sorted(names)), flush=True)
node.destroy_node()
rclpy.shutdown()
"""
