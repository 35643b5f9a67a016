"""The study's section 4.3 exercise: fingers held still, pen released.

"The fingers were made to remain immobile and 16 centimeters apart ... The pen
was initialized with its center of mass at (2, 0, 0) cm and with an initial
angle of 0.  This exercise leads to the pen falling onto the lower finger and
slipping to the side it is offset to, leading to contact with the upper finger
as it rotates around the bottom one.  ... the friction from the slippage on
both fingers brings the pen to a stop."

A 16 cm spacing is longer than the pen (132 mm) and would never let it touch
the upper finger; we read it as a 16 mm surface gap (docs/model.md, "A-drop-gap"),
which is a parameter here.

numpy, the kernel and the configuration loader are imported inside the
functions: the exercise's constants (:data:`DROP_GAP`, ...) are read by
``pen-hand --help``, which must stay free of heavy imports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from pen_common.core.params import Config

__all__ = [
    "DROP_GAP",
    "DROP_OFFSET",
    "DROP_DURATION",
    "DROP_MAX_DURATION",
    "REST_SPEED",
    "REST_RATE",
    "DropResult",
    "check_drop_inputs",
    "drop_config",
    "run_drop",
    "BOUNCE_HEIGHT",
    "Bounce",
    "apparent_restitution",
]

#: surface gap between the still fingertips [m]: section 4.3's "16 centimeters", read as
#: 16 mm (docs/model.md, "A-drop-gap")
DROP_GAP = 0.016
#: initial x of the pen's centre [m]: section 4.3, "center of mass at (2, 0, 0) cm"
DROP_OFFSET = 0.02
#: simulated time of the exercise [s] (ours: the pen is at rest well before)
DROP_DURATION = 1.0
#: the longest drop simulated [s]: every physics step is recorded (23 float64 columns, 40 000 steps/s:
#: 74 MB for 10 s); the pen is at rest after 0.35 s
DROP_MAX_DURATION = 10.0
# a pen counts as at rest when its speeds stay below these to the end
REST_SPEED = 1e-3  # m/s
REST_RATE = 1e-2  # rad/s


@dataclass
class DropResult:
    """Outcome of the drop exercise (times in s, lengths in m, angles in rad)."""

    gap: float
    offset: float
    duration: float
    t_contact_lower: float | None
    t_contact_upper: float | None
    t_rest: float | None
    t_free_fall: float  # analytic: sqrt(2 h / g) to the first contact
    final_x: float
    final_y: float
    final_angle: float
    lost_reason: str | None
    contact_switches: int = 0  # every contact mode switch (begin, end, stick, slip; both fingertips)
    t: np.ndarray | None = field(repr=False, default=None)
    rows: np.ndarray | None = field(repr=False, default=None)

    def summary(self) -> dict:
        """The scalar outcome as a JSON-ready dict, with ``pen_lost``."""
        keys = (
            "gap",
            "offset",
            "duration",
            "t_contact_lower",
            "t_contact_upper",
            "t_rest",
            "t_free_fall",
            "final_x",
            "final_y",
            "final_angle",
            "lost_reason",
        )
        out = {k: getattr(self, k) for k in keys}
        out["pen_lost"] = self.lost_reason is not None
        return out


def check_drop_inputs(gap: float = DROP_GAP, offset: float = DROP_OFFSET, duration: float = DROP_DURATION) -> None:
    """ValueError naming the first of ``gap``, ``offset``, ``duration`` that is not allowed.

    Arithmetic only (no numpy, no configuration, no kernel), so a command line can be
    refused at once; the check against the pen's width needs the configuration and is
    :func:`drop_config`'s.
    """
    if not (math.isfinite(gap) and gap > 0):
        raise ValueError(f"drop gap = {gap!r}: must be a finite number > 0 [m]")
    if not math.isfinite(offset):
        raise ValueError(f"drop offset = {offset!r}: must be a finite number [m]")
    if not (math.isfinite(duration) and 0 < duration <= DROP_MAX_DURATION):
        raise ValueError(f"drop duration = {duration!r}: must be a finite number > 0 and <= {DROP_MAX_DURATION:g} [s]")


def drop_config(gap: float = DROP_GAP, offset: float = DROP_OFFSET, base: Config | None = None, overrides=()) -> Config:
    """Configuration of the exercise: hand locked, fingertip surfaces ``gap`` apart
    and symmetric about the wrist axis, pen horizontal at ``(offset, 0)``."""
    check_drop_inputs(gap, offset)
    if not base:
        from pen_common.core.params import load_config  # lazy: see run_drop

        base = load_config()
    tip = base.world.finger.tip_radius
    width = base.world.pen.width
    if gap < width:
        raise ValueError(f"drop gap = {gap!r} m: narrower than the pen (w = {width} m); allowed: >= w")
    centre = 0.5 * gap + tip
    settings = {
        "hand.locked": True,
        "initial.finger_upper": centre,
        "initial.finger_lower": centre,
        "initial.pen_x": offset,
        "initial.pen_y": 0.0,
        "initial.pen_angle": 0.0,
        "initial.wrist_angle": 0.0,
    }
    cfg = base.with_overrides(settings)
    return cfg.with_overrides(overrides) if overrides else cfg


def run_drop(
    gap: float = DROP_GAP,
    offset: float = DROP_OFFSET,
    duration: float = DROP_DURATION,
    base: Config | None = None,
    overrides=(),
    record_every: int = 4,
) -> DropResult:
    """Run the section 4.3 drop and time its events.

    Parameters
    ----------
    gap : float
        Surface gap between the fingertips [m].
    offset : float
        Initial x of the pen's centre [m] (the study: :data:`DROP_OFFSET`).
    duration : float
        Simulated time [s].
    record_every : int
        Physics steps between recorded rows (event times are resolved to it).
    """
    # every input is checked before the kernel (numba) is imported: a bad one is refused at once
    check_drop_inputs(gap, offset, duration)
    cfg = drop_config(gap, offset, base, overrides)

    # lazy: `pen-hand --help` reads this module's defaults, and must not load numpy and numba
    import numpy as np

    from pen_sim_node.core import kernel as K
    from pen_sim_node.core.plant import Plant

    n_steps = int(round(duration / cfg.world.timing.physics_step))
    plant = Plant(cfg, record_every=record_every, record_capacity=n_steps // record_every + 1)
    lost = None
    chunk = plant.steps_per_sample
    while plant.steps < n_steps:
        plant.advance(min(chunk, n_steps - plant.steps))
        lost = plant.lost_reason()
        if lost:
            break
    rows = plant.recorded()
    t = rows[:, K.REC["t"]]
    up = rows[:, K.REC["contact_upper_active"]] > 0
    lo = rows[:, K.REC["contact_lower_active"]] > 0
    t_lo = float(t[np.argmax(lo)]) if lo.any() else None
    t_up = float(t[np.argmax(up)]) if up.any() else None
    speed = np.hypot(rows[:, K.REC["pen_vx"]], rows[:, K.REC["pen_vy"]])
    rate = np.abs(rows[:, K.REC["pen_rate"]])
    moving = (speed > REST_SPEED) | (rate > REST_RATE)
    t_rest = None
    if lost is None and len(t) and not moving[-1]:
        last = np.nonzero(moving)[0]
        t_rest = float(t[last[-1] + 1]) if len(last) else float(t[0])
    # free fall of the pen's lower face onto the lower fingertip's top
    world = cfg.world
    tip, width, g = world.finger.tip_radius, world.pen.width, world.gravity
    fall = cfg.sim.initial.finger_lower - tip - 0.5 * width
    t_ff = math.sqrt(2 * fall / g) if g > 0 else math.inf
    return DropResult(
        gap=gap,
        offset=offset,
        duration=duration,
        t_contact_lower=t_lo,
        t_contact_upper=t_up,
        t_rest=t_rest,
        t_free_fall=t_ff,
        final_x=float(plant.y[K.X]),
        final_y=float(plant.y[K.Y]),
        final_angle=float(plant.y[K.Q]),
        lost_reason=lost,
        contact_switches=plant.contact_switches(),
        t=t,
        rows=rows,
    )


#: fall of the pen's lower face onto the lower fingertip in :func:`apparent_restitution` [m] (the drop's 4 mm)
BOUNCE_HEIGHT = 0.004


@dataclass
class Bounce:
    """One centred bounce of the pen on the lower fingertip (speeds in m/s, time in s)."""

    restitution: float  # ε of eq 2.2, the parameter
    impact_speed: float  # δ̇₋: the pen's speed when it touches
    rebound_speed: float  # its upward speed when the contact ends (0 if it never does)
    apparent_restitution: float  # rebound / impact speed
    contact_duration: float | None  # s, None if the contact has not ended

    def summary(self) -> dict:
        return dict(self.__dict__)


def apparent_restitution(
    base: Config | None = None, height: float = BOUNCE_HEIGHT, overrides=(), duration: float = 0.1
) -> Bounce:
    """Drop the horizontal pen, centred, ``height`` onto the still lower fingertip and
    measure its rebound: eq 2.2 returns ε·δ̇₋ from an impact under no other force, but
    gravity keeps acting during the contact, so the apparent restitution (rebound
    speed over impact speed) of a slow bounce is lower (docs/model.md, "δ̇₋ and the
    apparent restitution" [A-approach-memory]).  Friction plays no part (no slip)."""
    if not base:
        from pen_common.core.params import load_config  # lazy: see run_drop

        base = load_config()
    tip, width = base.world.finger.tip_radius, base.world.pen.width
    settings = {
        "hand.locked": True,
        "initial.finger_upper": 0.1,
        "initial.finger_lower": tip + 0.5 * width + height,
        "initial.pen_x": 0.0,
        "initial.pen_y": 0.0,
        "initial.pen_angle": 0.0,
        "initial.wrist_angle": 0.0,
    }
    cfg = base.with_overrides(settings)
    if overrides:
        cfg = cfg.with_overrides(overrides)

    from pen_sim_node.core import kernel as K  # lazy: see run_drop
    from pen_sim_node.core.plant import Plant

    plant = Plant(cfg)
    n_max = int(round(duration / plant.dt))
    impact, t_on, t_off = None, None, None
    for _ in range(n_max):
        plant.advance(1)
        active = plant.co[1, K.CO_ACTIVE] != 0.0
        if active and impact is None:
            impact, t_on = float(plant.cm[1, K.CM_APPROACH]), plant.t
        if impact is not None and not active:
            t_off = plant.t
            break
    if impact is None:
        raise ValueError(f"the pen did not reach the lower fingertip in {duration} s")
    rebound = max(float(plant.y[K.VY]), 0.0) if t_off is not None else 0.0
    return Bounce(
        restitution=cfg.sim.contact.restitution,
        impact_speed=impact,
        rebound_speed=rebound,
        apparent_restitution=rebound / impact,
        contact_duration=None if t_off is None or t_on is None else t_off - t_on,
    )
