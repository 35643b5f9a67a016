"""A nearly plastic contact (issue 11): beta derived from a restitution below the solver's limit is
refused with a ConfigError that names the parameter, its value and what is allowed (it used to be
scipy's "f(a) and f(b) must have different signs")."""

from __future__ import annotations

import math

import pytest

from pen_common.core.params import RESTITUTION_MIN_DERIVED, ConfigError, beta_from_restitution, load_config


def _balance(beta: float, eps: float) -> float:
    return math.log1p(beta) - math.log1p(-beta * eps) - beta * (1.0 + eps)


@pytest.mark.parametrize("eps", [RESTITUTION_MIN_DERIVED, 0.05, 0.2, 0.5, 0.99])
def test_beta_solves_the_energy_balance_down_to_the_limit(eps):
    beta = beta_from_restitution(eps)
    assert 0.0 < beta < 1.0 / eps  # eq 2.2 stays positive
    # the balance changes sign within a relative 1e-9 of beta (it is steep near the pole 1/epsilon)
    assert _balance(beta * (1 - 1e-9), eps) < 0.0 < _balance(min(beta * (1 + 1e-9), (1 - 1e-13) / eps), eps)


@pytest.mark.parametrize("eps", [0.0335, 0.03, 0.029, 0.01, 1e-6])
def test_a_restitution_below_the_limit_is_a_clear_config_error(eps):
    with pytest.raises(ConfigError) as err:
        beta_from_restitution(eps)
    text = str(err.value)
    assert "'pen_sim.contact.restitution'" in text and repr(eps) in text
    assert f">= {RESTITUTION_MIN_DERIVED}" in text and "beta_from_restitution: false" in text
    assert "different signs" not in text


def test_load_config_refuses_it_and_a_given_beta_still_works():
    with pytest.raises(ConfigError, match=r"restitution' = 0\.01: too small"):
        load_config(overrides=["pen_sim.contact.restitution=0.01"])
    # the way out the message names: beta given, below 1/epsilon
    cfg = load_config(
        overrides=[
            "pen_sim.contact.restitution=0.01",
            "pen_sim.contact.beta_from_restitution=false",
            "pen_sim.contact.inverse_restitution=1.0",
        ]
    )
    assert cfg.derived["contact.beta"] == 1.0
    # and the limit itself loads with the default parameters (the step is within the stability bound)
    assert (
        load_config(overrides=[f"pen_sim.contact.restitution={RESTITUTION_MIN_DERIVED}"]).derived["contact.beta"] > 29
    )


def test_the_limit_is_where_the_solver_s_bracket_ends():
    """Just above the limit the root is still bracketed; the limit is not far above where it stops being so."""
    upper = (1.0 - 1e-12) / RESTITUTION_MIN_DERIVED
    assert _balance(upper, RESTITUTION_MIN_DERIVED) > 0.0
    assert _balance((1.0 - 1e-12) / 0.033, 0.033) < 0.0


def test_the_shipped_betas_are_the_solver_s_bit_for_bit_and_the_shipped_restitution_is_one():
    """SHIPPED_BETA only saves the scipy import: every entry is exactly what the solver gives, and the
    shipped configuration's ε has one (else every start-up pays the import again)."""
    from pen_common.core.params import SHIPPED_BETA, solve_beta

    assert SHIPPED_BETA
    for eps, beta in SHIPPED_BETA.items():
        assert solve_beta(eps) == beta, eps
    assert load_config().sim.contact.restitution in SHIPPED_BETA
