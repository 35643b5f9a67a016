"""The admissibility of a calibrated set: what a default must keep beyond its claim score.

Here the check added in issue 20 after the servo front's rule pick (s22-010694, 3.78 / 6 by the strict
check) turned out to lose the pen at 1-3 rad/s, below the scoring band (4-25 rad/s): the pen held at the
low frequencies where Figure 6.3 starts, and a screen that re-screens sets found admissible before it existed.
"""

from __future__ import annotations

import pytest

from pen_common.core.params import load_config
from pen_lab.core.experiments import admissibility as AD
from pen_lab.core.experiments import front_check as FC
from pen_lab.core.experiments.defaults import LOW_OMEGAS

#: the servo front's s22-010694 (docs/results.md, "The servo front, screened"): the rule's pick of
#: stop 24, which drops the pen within the first second at 1 rad/s
LOSES_LOW = {
    "pen_controller.kind": "study",
    "pen_controller.manipulation.feedback": "wrist",
    "pen_controller.manipulation.rate_reference": False,
    "pen_controller.manipulation.rate": "sampled",
    "pen_controller.manipulation.gain_units": "N_m_per_rad",
    "pen_sim.friction.mu_static": 0.9053816851613345,
    "pen_sim.contact.restitution": 0.45604582035790575,
    "pen_sim.friction.stick_stiffness": 8139.978441315734,
    "pen_sim.friction.stick_damping": 100.0,
    "pen_sim.friction.smoothing": 86706.63013755599,
    "pen_controller.grasp.gain": 348.0806358018042,
    "pen_controller.grasp.penetration_ref": 8.282342762987861e-05,
    "base.inertia": 3.4601897661463245e-05,
    "pen_controller.manipulation.stiffness": 0.03100286458563453,
    "pen_controller.manipulation.damping": 0.0012035786386577262,
}


@pytest.fixture(scope="module")
def base():
    return load_config(None, [])


def test_the_default_holds_the_pen_at_1_to_3_rad_s_and_the_servo_pick_does_not(base):
    assert LOW_OMEGAS == (1.0, 2.0, 3.0)
    assert AD.held_at_low_frequencies(base, {})
    assert not AD.held_at_low_frequencies(base, LOSES_LOW)


def test_the_low_frequency_check_reads_a_full_grid_s_rows_instead_of_running_them(base):
    held = [{"omega": w, "pen_lost": False} for w in (1.0, 2.0, 3.0, 4.0)]
    lost = [dict(r, pen_lost=r["omega"] == 2.0) for r in held]
    faulted = [dict(r, fault="PlantFault: runaway" if r["omega"] == 3.0 else None) for r in held]
    # the rows decide, whatever the configuration would do (LOSES_LOW loses the pen when run)
    assert AD.held_at_low_frequencies(base, LOSES_LOW, rows=held)
    assert not AD.held_at_low_frequencies(base, {}, rows=lost)
    assert not AD.held_at_low_frequencies(base, {}, rows=faulted)
    # rows without the low frequencies (a scoring grid from 4 rad/s): the runs are made
    assert not AD.held_at_low_frequencies(base, LOSES_LOW, rows=held[3:])


def test_admissible_needs_every_check_and_an_older_screen_is_screened_again():
    rows = [{"omega": 19.0, "pen_lost": False, "pen_offset_max": 1e-3}]
    ok = {"rows": rows, "drop_rest_s": 0.3, "held_with_delay": True, "estimator_follows": True, "held_low": True}
    assert AD.admissible(ok)
    for key, bad in (
        ("held_low", False),
        ("held_with_delay", False),
        ("estimator_follows", False),
        ("drop_rest_s", 0.7),
    ):
        assert not AD.admissible(dict(ok, **{key: bad})), key
    assert not AD.admissible({k: v for k, v in ok.items() if k != "held_low"})  # never checked: not admissible
    # a row of admissible.jsonl: final when refused, or admissible with held_low; an older admissible one is not
    assert FC.screened({"id": "a", "admissible": False, "failed": "drop"})
    assert FC.screened({"id": "b", "admissible": True, "held_low": True})
    assert not FC.screened({"id": "c", "admissible": True})


def test_admissible_ids_leave_out_sets_screened_before_the_low_frequency_check(tmp_path):
    import json

    rows = [
        {"id": "old", "admissible": True},
        {"id": "new", "admissible": True, "held_low": True},
        {"id": "lost-low", "admissible": False, "failed": "low", "held_low": False},
    ]
    (tmp_path / "admissible.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert FC.admissible_ids(tmp_path) == {"new"}
    assert FC.admissible_ids(tmp_path / "none") is None


def test_a_strict_check_written_before_the_low_frequency_check_is_read_from_its_lost_frequencies():
    old = {"admissibility": {"admissible": True}, "lost_omegas": [1.0, 2.0, 3.0, 29.0]}
    assert not AD.strict_admissible(old)
    assert AD.strict_admissible(dict(old, lost_omegas=[29.0, 30.0]))
    assert AD.strict_admissible({"admissibility": {"admissible": True, "held_low": True}, "lost_omegas": []})
    assert not AD.strict_admissible({"admissibility": {"admissible": False}, "lost_omegas": []})


def test_the_rule_across_searches_ranks_every_admissible_checked_set_and_keeps_the_round_1_set_once(tmp_path):
    import json

    def write(folder, rows):
        folder.mkdir()
        robust = [{"id": i, "kind": "study", "n_fitted": n, "robust": {"perturbation_kept": 1.0}} for i, n, _ in rows]
        check = [{"id": i, "kind": "study", "n_fitted": n, "strict": st} for i, n, st in rows]
        for name, data in (("robust.jsonl", robust), ("check.jsonl", check)):
            (folder / name).write_text("".join(json.dumps(r) + "\n" for r in data))

    def strict(lost=(), ok=True, **sc):
        return {"scores": sc, "total": sum(sc.values()), "lost_omegas": list(lost), "admissibility": {"admissible": ok}}

    write(
        tmp_path / "front",
        [("d", 2, strict(a=1.0, d=1.0)), ("round1-default", 7, strict(a=1.0, c=1.0, b=0.5))],
    )
    write(
        tmp_path / "other",
        [
            ("three", 9, strict(a=1.0, d=1.0, e=1.0)),  # three claims: first, whatever it fits
            ("low", 3, strict(lost=(1.0, 2.0), a=1.0, b=1.0, d=1.0, c=1.0)),  # four, but lost at 1-2 rad/s (old row)
            ("bad", 1, strict(ok=False, a=1.0, b=1.0, c=1.0, d=1.0)),  # four, inadmissible
            ("round1-default", 7, strict(a=0.0)),  # the second search's copy of the round-1 set: not read again
        ],
    )
    ranked = FC.rank_across([tmp_path / "front", tmp_path / "other"])
    assert [r["id"] for r in ranked] == ["three", "round1-default", "d"]  # round 1: 2 reproduced + 1 partly
    assert ranked[0]["search"] == str(tmp_path / "other") and ranked[1]["search"] == str(tmp_path / "front")
    with pytest.raises(Exception, match="robust.jsonl. not found"):
        FC.rank_across([tmp_path / "missing"])
