"""The kernel writes its contact outputs in full only where they are read: skipping them between
changes nothing of the physics, and every recorded row, the last step and a fault's step hold them all.

These compare the kernel with itself (one-step calls, where every step is a call's last, against long
calls); that the kernel gives the numbers it gave before a speed change is
``benchmarks/eval_identity.py``'s proof, run against the code before (docs/results.md, "Search speed").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pen_common.core.params import load_config
from pen_common.core.records import Command
from pen_sim_node.core import kernel as K
from pen_sim_node.core.plant import Plant, PlantFault

CFG = load_config()
STEPS, CALL = 6000, 500  # 0.12 s at the default 20 µs step, in 12 calls of 10 ms
TORQUE = 0.03  # N m, reversed at each call: the grasp slips and sticks again


def _driven(record_every: int, cfg=CFG, step_by_step: bool = False) -> Plant:
    plant = Plant(cfg, record_every=record_every, record_capacity=STEPS)
    for c in range(STEPS // CALL):
        plant.set_command(Command(TORQUE if c % 2 else -TORQUE, 0.0, 0.0))
        if step_by_step:  # every step is its call's last: every one evaluated in full
            for _ in range(CALL):
                plant.advance(1)
        else:  # within a call, only the recorded steps and the last are evaluated in full
            plant.advance(CALL)
    return plant


def _same_bits(a, b) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.tobytes() == b.tobytes(), np.flatnonzero(a.view(np.uint64) != b.view(np.uint64))


@pytest.mark.parametrize(
    "overrides",
    [{}, {"friction.stick_damping": 0.0}, {"timing.locate_events": False}],
    ids=["default", "eta_zero", "unlocated"],
)
def test_skipped_outputs_change_no_state_and_every_recorded_row_is_whole(overrides):
    cfg = CFG.with_overrides(overrides)
    whole = _driven(1, cfg, step_by_step=True)
    sparse = _driven(7, cfg)
    assert whole.contact_switches() > 20, "the grasp must switch modes for this test to see anything"
    sticks = whole.recorded()[:, 1 + K.NSTATE + 1]
    assert 0.0 < sticks.mean() < 1.0, "both sliding and sticking rows are needed"
    # bit for bit: the state, the contacts' memory, the last step's outputs (a call's last step, not
    # a recorded one: CALL is no multiple of 7) and every recorded row but its time, which each call
    # counts from its own start
    assert CALL % 7 != 0
    _same_bits(sparse.y, whole.y)
    _same_bits(sparse.cm, whole.cm)
    _same_bits(sparse.co, whole.co)
    rows = [c * CALL + k for c in range(STEPS // CALL) for k in range(CALL) if (k + 1) % 7 == 0]
    _same_bits(sparse.recorded()[:, 1:], whole.recorded()[rows, 1:])
    np.testing.assert_allclose(sparse.recorded()[:, 0], whole.recorded()[rows, 0], rtol=0, atol=1e-12)


def test_the_last_steps_outputs_are_those_of_its_state():
    plant = _driven(0)
    again = Plant(CFG)
    again.y[:], again.cm[:] = plant.y, plant.cm
    again.advance(0)  # zero steps: the outputs at the start state, evaluated in full
    # δ, s and α are the state's geometry, whatever the last step's spring advanced
    for col in (K.CO_DELTA, K.CO_S, K.CO_ALPHA, K.CO_ALPHA_RATE, K.CO_PX, K.CO_PY, K.CO_ACTIVE):
        _same_bits(plant.co[:, col], again.co[:, col])
    assert plant.co[:, K.CO_FN].max() > 0.0


def _flying() -> Plant:
    # the pen far off and flying: x grows 2e303 a step from 1.7e308 and overflows after about 4 900 steps
    plant = Plant(CFG)
    plant.y[K.X], plant.y[K.VX] = 1.7e308, 1e308
    return plant


def test_a_step_that_turns_non_finite_reports_its_own_outputs():
    plant = _flying()
    with pytest.raises(PlantFault, match="pen x"):
        plant.advance(100_000)  # the fault in the call's middle
    # the same fault found one step a call: the same step, state and outputs
    stepped = _flying()
    with pytest.raises(PlantFault, match="pen x"):
        for _ in range(100_000):
            stepped.advance(1)
    assert 4000 < plant.steps == stepped.steps < 6000
    _same_bits(plant.y, stepped.y)
    _same_bits(plant.co, stepped.co)
    # the outputs are the non-finite state's (an evaluation skipped would leave a finite s from before)
    assert not np.isfinite(plant.co[:, K.CO_S]).any(), plant.co[:, K.CO_S]


ETA_ZERO = Plant(CFG.with_overrides({"friction.stick_damping": 0.0})).P


def _exponent(spring, slip, P):
    """η tanh(γ s) v_x and its d/ds computed in full (kernel.adhesion_exponent without its η = 0 path)."""
    th = math.tanh(P[K.P_GAMMA] * spring)
    return P[K.P_ETA] * th * slip, P[K.P_ETA] * P[K.P_GAMMA] * (1.0 - th * th) * slip


@pytest.mark.parametrize("spring", [1e-6, -3e-7, 0.0, -0.0, 2e-4])
@pytest.mark.parametrize("slip", [0.0, 1e-3, -0.02])
def test_without_adhesion_damping_the_force_is_the_spring_s_exactly(spring, slip):
    # η = 0 skips tanh and exp: eq 2.3 in full gives the same bits, since exp(0) = 1
    P = ETA_ZERO
    assert P[K.P_ETA] == 0.0
    full = -P[K.P_KS] * spring * math.exp(_exponent(spring, slip, P)[0])
    _same_bits(K.adhesion_force(spring, slip, P), full)


@pytest.mark.parametrize("force", [1e-3, -0.05, 0.0])
@pytest.mark.parametrize("slip", [0.0, 1e-3, -0.02])
def test_without_adhesion_damping_sticking_starts_where_the_full_newton_steps_lead(force, slip):
    # kernel.stick_extension's Newton iteration, in Python on the full formula: the same spring
    P = ETA_ZERO
    ks, s = P[K.P_KS], -force / P[K.P_KS]
    if force != 0.0:
        for _ in range(30):
            e, de = _exponent(s, slip, P)
            ex = math.exp(e)
            g, dg = ks * s * ex + force, ks * ex * (1.0 + s * de)
            if dg <= 0.0:
                break
            step = g / dg
            s -= step
            if abs(step) <= 1e-15 + 1e-13 * abs(s):
                break
    else:
        s = 0.0
    _same_bits(K.stick_extension(force, slip, P), s)
