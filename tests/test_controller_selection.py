"""`pen_controller.kind` selects the controller core everywhere; real-time runs default to the
delay-tolerant one unless `--set` chooses."""

from __future__ import annotations

import pytest

from pen_common.core.params import ConfigError, load_config
from pen_common.core.schema import CONTROLLER_KINDS
from pen_controller_node.core.controller import ImpedanceController
from pen_controller_node.core.predictive import PredictiveController
from pen_controller_node.core.select import make_controller
from pen_hand.core.inprocess import run


def test_every_kind_builds_its_controller_and_reports_it():
    built = {k: make_controller(load_config(overrides={"pen_controller.kind": k})) for k in CONTROLLER_KINDS}
    assert isinstance(built["study"], ImpedanceController) and isinstance(built["predictive"], PredictiveController)
    assert {k: c.kind for k, c in built.items()} == {k: k for k in CONTROLLER_KINDS}
    assert load_config().controller.kind == "study"  # the study's reproduction is the default


def test_the_loop_runs_the_selected_controller():
    a = run(load_config(), duration=0.3, record_rate_hz=None)
    b = run(load_config(overrides={"pen_controller.kind": "predictive"}), duration=0.3, record_rate_hz=None)
    assert (a.meta["controller"], b.meta["controller"]) == ("study", "predictive")
    assert (a.command["wrist_torque"] != b.command["wrist_torque"]).any()


def test_an_unknown_kind_is_refused_before_anything_runs():
    with pytest.raises(ConfigError, match="pen_controller.kind"):
        load_config(overrides={"pen_controller.kind": "mpc"})


def test_real_time_runs_default_to_the_delay_tolerant_controller():
    from pen_hand.cli.run import REALTIME_KIND, _sets_controller_kind

    assert REALTIME_KIND == "predictive"
    assert not _sets_controller_kind(["reference.frequency=12"])
    assert _sets_controller_kind(["pen_controller.kind=study"]) and _sets_controller_kind(["kind=study"])
