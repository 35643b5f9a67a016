"""A ShellNode whose timer (the executor's thread) and identified subscription (a taking thread) both
fire every few milliseconds, for tests/integration/test_callback_threads.py.

    python callback_probe_node.py MODE --ros-args --params-file config/pen_hand.yaml

It publishes to itself from its timer; each callback notes its thread and whether another callback of
the node was running meanwhile (a flag held for a millisecond).  After SAMPLES samples it prints one
JSON line and ends (exit 0).  MODE ``raise``: the first sample's callback raises ValueError instead.
"""

from __future__ import annotations

import json
import sys
import threading
import time

from rclpy.qos import QoSProfile
from std_msgs.msg import String

from pen_common.ros import graph, identified
from pen_common.ros.node_shell import ShellNode, steady_clock
from pen_common.ros.spin import spin

TOPIC = "/callback_probe"
SAMPLES = 150
#: how long each callback stays inside (its flag up) [s]: long enough that two threads without the lock overlap
INSIDE_S = 0.001
RAISE = sys.argv[1] == "raise"


class CallbackProbe(ShellNode):
    def __init__(self) -> None:
        super().__init__(graph.SENSORS)  # a node of the graph: its section's parameters, from the file
        self.inside = False
        self.overlaps = 0
        self.ticks = 0
        self.samples = 0
        self.sample_threads: set[str] = set()
        self.pub = self.create_publisher(String, TOPIC, QoSProfile(depth=50))
        self.sub = identified.IdentifiedSubscription(self, String, TOPIC, QoSProfile(depth=50), self.on_sample)
        self.create_timer(0.002, self.on_tick, clock=steady_clock())
        #: what this node would wait for before announcing itself: nobody publishes /clock here
        self.clock_unmatched = [why for why in self.unmatched() if why.startswith(graph.CLOCK_TOPIC)]

    def _stay_inside(self) -> None:
        if self.inside:
            self.overlaps += 1
        self.inside = True
        time.sleep(INSIDE_S)
        self.inside = False

    def on_tick(self) -> None:
        self._stay_inside()
        self.ticks += 1
        self.pub.publish(String(data=str(self.ticks)))

    def on_sample(self, msg, gid: str) -> None:
        if RAISE:
            raise ValueError("a callback failed on purpose")
        self._stay_inside()
        self.samples += 1
        main = threading.main_thread().ident
        self.sample_threads.add("main" if threading.get_ident() == main else "other")
        if self.samples == SAMPLES:
            report = {"overlaps": self.overlaps, "ticks": self.ticks, "samples": self.samples}
            report["clock_unmatched"] = self.clock_unmatched
            print(json.dumps({**report, "sample_threads": sorted(self.sample_threads)}), flush=True)
            self.exit_code = 0


if __name__ == "__main__":
    spin(CallbackProbe, name="callback_probe")
