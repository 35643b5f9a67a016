"""A live parameter change goes on from the running controller (found by a review): the reference keeps its
phase (a change of ω from 19 to 18 rad/s at 1.5 s moved q_r by 0.69 rad in one tick: the controller was
rebuilt, q_r = A sin(ω't)), the state is kept (every change wiped the predictive controller's command history
and filters), and the predictive controller refuses the study's gains, which it does not read."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from pen_common.core.params import load_config
from pen_common.core.records import Command
from pen_controller_node.core.select import changed_live, make_controller

KINDS = ("study", "predictive")


def _cfg(kind: str, **overrides):
    return load_config(overrides={"pen_controller.kind": kind, **overrides})


@pytest.mark.parametrize("kind", KINDS)
def test_state_lists_what_reset_sets(kind):
    """``STATE`` is what a live change carries over: exactly what :meth:`reset` assigns, so it cannot drift."""
    c = make_controller(_cfg(kind))
    assigned: list[str] = []

    class Tracing(type(c)):  # type: ignore[misc]
        def __setattr__(self, name, value):
            assigned.append(name)
            super().__setattr__(name, value)

    c.__class__ = Tracing
    c.reset()
    assert set(assigned) == set(type(c).__mro__[1].STATE)


@pytest.mark.parametrize("kind", KINDS)
def test_a_change_of_omega_keeps_the_reference_s_phase_and_the_state(kind):
    t = 1.5
    old = make_controller(_cfg(kind))
    old.count, old.held = 7, Command(0.1, 0.2, 0.3, 1_490_000_000)
    new = changed_live(old, _cfg(kind, **{"reference.frequency": 18.0}), t)
    assert new.count == 7 and new.held == old.held
    q_old, _ = old.reference(t)
    q_new, rate_new = new.reference(t)
    assert q_new == pytest.approx(q_old, abs=1e-12)
    a = old.amplitude
    assert rate_new == pytest.approx(a * 18.0 * math.cos(19.0 * t), rel=1e-12)  # the phase goes on at ω' = 18
    # one tick later q_r moves as a sine of 18 rad/s does, not by the 0.69 rad of a restart at phase 18 t
    step = abs(new.reference(t + 0.01)[0] - q_new)
    assert step <= a * 18.0 * 0.01 * 1.0001


@pytest.mark.parametrize("kind", KINDS)
def test_a_change_that_changes_nothing_leaves_the_reference_bit_for_bit(kind):
    old = make_controller(_cfg(kind))
    new = changed_live(old, _cfg(kind), 2.37)
    for t in (0.0, 0.01, 1.0, 2.37, 4.99):
        assert new.reference(t) == old.reference(t)


def test_the_predictive_controller_refuses_the_study_s_gains_live():
    from pen_controller_node.ros.controller_node import ControllerNode

    predictive = SimpleNamespace(controller=make_controller(_cfg("predictive")))
    reason = ControllerNode.refuse_live(predictive, ["manipulation.stiffness", "reference.frequency"])
    assert reason is not None and "manipulation.stiffness" in reason and "predictive" in reason
    assert "reference.frequency" not in reason.split(";")[0]
    assert ControllerNode.refuse_live(predictive, ["reference.frequency"]) is None
    study = SimpleNamespace(controller=make_controller(_cfg("study")))
    assert ControllerNode.refuse_live(study, ["manipulation.stiffness", "grasp.gain"]) is None
