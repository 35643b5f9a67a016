"""The frequency sweep's specification: the ω grid, what one sweep runs, its identity.

:class:`SweepSpec` says what a sweep of study section 6.2 (Figure 6.3) runs;
:func:`config_identity` and :meth:`SweepSpec.identity` are what two output
folders must share to hold the same experiment (:mod:`.sweep_folder`);
:func:`point_config` is the configuration of one point.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

from pen_lab.core.experiments.defaults import AMPLITUDE, DURATION, OMEGA_MAX, OMEGA_MIN, OMEGA_STEP, RECORD_RATE_HZ

__all__ = [
    "FORMAT_VERSION",
    "KIND",
    "PER_POINT_KEYS",
    "SweepInterrupted",
    "SweepError",
    "omega_grid",
    "parse_omegas",
    "SweepSpec",
    "config_identity",
    "point_config",
    "point_name",
]

FORMAT_VERSION = 1
KIND = "frequency_response"
# parameters the sweep sets per point; not part of a folder's identity
PER_POINT_KEYS = ("pen_controller.reference.frequency", "pen_controller.reference.amplitude", "pen_hand.duration")


class SweepError(ValueError):
    """Bad sweep input (range, duration, amplitude, output folder): raised before anything runs."""


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: the points finished are kept, with sweep.csv and sweep.json of them (the text
    says how many, where, and that the same command resumes)."""


#: the most points a sweep's grid may have (the study's has 60)
MAX_POINTS = 10_000
#: the highest forcing frequency a sweep takes [rad/s]: three times the 100 Hz controller's Nyquist
#: frequency (314 rad/s), where the sampled reference no longer resembles a sine
OMEGA_LIMIT = 1000.0
#: the most simulated seconds of one point (as ``duration``'s own limit)
POINT_LIMIT_S = 3600.0


def omega_grid(start: float = OMEGA_MIN, stop: float = OMEGA_MAX, step: float = OMEGA_STEP) -> tuple[float, ...]:
    """Forcing frequencies start, start+step, ..., up to stop inclusive [rad/s].

    Raises
    ------
    SweepError
        If the range is empty or reversed, or a bound or the step is not a positive finite number.
    """
    for name, v in (("omega_min", start), ("omega_max", stop), ("omega_step", step)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise SweepError(f"{name} = {v!r}: not a finite number; allowed: a number > 0 [rad/s]")
    if start <= 0:
        raise SweepError(f"omega_min = {start!r}: allowed: > 0 rad/s (ω = 0 is no forcing)")
    if step <= 0:
        raise SweepError(f"omega_step = {step!r}: allowed: > 0 rad/s")
    if stop < start:
        raise SweepError(
            f"frequency range {start:g}..{stop:g} rad/s is reversed (omega_max < omega_min); "
            f"allowed: omega_min <= omega_max"
        )
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > MAX_POINTS:
        # a step of 1e-9 rad/s built a grid of 1e11 points before anything said so
        raise SweepError(
            f"omega_step = {step!r}: {n} points from {start:g} to {stop:g} rad/s; allowed: at most {MAX_POINTS} points"
        )
    return tuple(round(start + i * step, 9) for i in range(n))


def parse_omegas(text: str) -> tuple[float, ...]:
    """``"4,12,20"`` -> (4.0, 12.0, 20.0); each must be a positive number."""
    out = []
    for part in text.replace(" ", "").split(","):
        if not part:
            continue
        try:
            v = float(part)
        except ValueError:
            raise SweepError(
                f"omegas: '{part}' is not a number; allowed: comma-separated numbers > 0 [rad/s]"
            ) from None
        if not (math.isfinite(v) and v > 0):
            raise SweepError(f"omegas: {v!r}: allowed: numbers > 0 [rad/s]")
        out.append(v)
    if not out:
        raise SweepError(f"omegas '{text}' holds no frequency; allowed: comma-separated numbers > 0 [rad/s]")
    return tuple(sorted(set(out)))


@dataclass(frozen=True)
class SweepSpec:
    """What one sweep runs.

    Attributes
    ----------
    omegas : tuple of float
        Forcing frequencies ω [rad/s], each > 0.
    amplitude : float
        A of q_r = A sin(ω t) [rad] (section 5.4: :data:`.defaults.AMPLITUDE`).
    duration : float or None
        Simulated seconds per point (section 6.2: :data:`.defaults.DURATION`).  Exclusive with
        ``settle``/``periods``.
    settle, periods : float, int or None
        Instead of a fixed duration: ``settle`` seconds of transient, then
        ``periods`` forcing periods 2π/ω (for Poincaré sections of equal
        length at every ω).
    record_rate_hz : float
        Rate of the high-rate plant record used for portraits and sections.
    runner : {"inprocess", "graph"}
        The closed loop in one process (fast, parallel) or the ROS node graph.
    """

    omegas: tuple
    amplitude: float = AMPLITUDE
    duration: float | None = DURATION
    settle: float | None = None
    periods: int | None = None
    record_rate_hz: float = RECORD_RATE_HZ
    runner: str = "inprocess"

    def validate(self) -> SweepSpec:
        """This spec, checked.

        Raises
        ------
        SweepError
            An empty or non-positive ω, an amplitude outside (0, 3] rad, a bad
            duration or settle/periods pair, record rate or runner.
        """
        if not self.omegas:
            raise SweepError("the frequency range is empty; allowed: at least one ω > 0 rad/s")
        for w in self.omegas:
            if not (isinstance(w, (int, float)) and math.isfinite(w) and 0 < w <= OMEGA_LIMIT):
                raise SweepError(f"ω = {w!r}: allowed: > 0 and <= {OMEGA_LIMIT:g} rad/s")
        if len(self.omegas) > MAX_POINTS:
            raise SweepError(f"{len(self.omegas)} frequencies; allowed: at most {MAX_POINTS}")
        if not (
            isinstance(self.amplitude, (int, float)) and math.isfinite(self.amplitude) and 0 < self.amplitude <= 3.0
        ):
            raise SweepError(
                f"amplitude = {self.amplitude!r}: allowed: > 0 and <= 3 rad (A of q_r = A sin ωt, section 5.4)"
            )
        if (self.settle is None) != (self.periods is None):
            raise SweepError("settle and periods go together (transient seconds, then forcing periods)")
        if self.settle is not None:
            if self.duration is not None:
                raise SweepError("give either duration or settle/periods, not both")
            if not (math.isfinite(self.settle) and self.settle >= 0):
                raise SweepError(f"settle = {self.settle!r}: allowed: >= 0 s")
            if not (isinstance(self.periods, int) and self.periods >= 1):
                raise SweepError(f"periods = {self.periods!r}: allowed: an integer >= 1")
            # before the folder is claimed: a point of 1e9 s failed only after experiment.json was written
            longest = max(self.settle + self.periods * 2 * math.pi / w for w in self.omegas)
            if longest > POINT_LIMIT_S:
                raise SweepError(
                    f"settle = {self.settle!r} s and periods = {self.periods}: the longest point is {longest:.4g} s of "
                    f"simulated time; allowed: at most {POINT_LIMIT_S:g} s"
                )
        else:
            if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration > 0):
                raise SweepError(f"duration = {self.duration!r}: allowed: > 0 s of simulated time")
            if self.duration > POINT_LIMIT_S:
                raise SweepError(f"duration = {self.duration!r}: allowed: <= {POINT_LIMIT_S:g} s")
        if not (math.isfinite(self.record_rate_hz) and self.record_rate_hz > 0):
            raise SweepError(f"record_rate = {self.record_rate_hz!r}: allowed: > 0 Hz")
        if self.runner not in ("inprocess", "graph"):
            raise SweepError(f"runner = {self.runner!r}: allowed: inprocess or graph")
        return self

    def duration_at(self, omega: float) -> float:
        """Simulated seconds of the point at ω."""
        if self.duration is not None:
            return float(self.duration)
        assert self.settle is not None and self.periods is not None  # validate(): both, without a duration
        return float(self.settle + self.periods * 2.0 * math.pi / omega)

    def settle_at(self, omega: float) -> float:
        """Start of the steady window (after transients) at ω [s]: ``settle``, or
        half the duration for fixed-duration sweeps."""
        if self.settle is not None:
            return float(self.settle)
        assert self.duration is not None  # validate(): a duration, without a settle
        return 0.5 * float(self.duration)

    def identity(self) -> dict:
        """What two folders must share to be the same experiment (the ω grid is not part of it)."""
        return {
            "kind": KIND,
            "format": FORMAT_VERSION,
            "amplitude": float(self.amplitude),
            "duration": self.duration,
            "settle": self.settle,
            "periods": self.periods,
            "record_rate_hz": float(self.record_rate_hz),
            "runner": self.runner,
        }


def config_identity(cfg) -> tuple[str, dict]:
    """(sha256, tree) of a configuration without the per-point keys."""
    tree = cfg.to_yaml_dict()
    for key in PER_POINT_KEYS:
        section, _, name = key.partition(".")
        node = tree[section]["ros__parameters"]
        parts = name.split(".")
        for p in parts[:-1]:
            node = node.get(p, {})
        node.pop(parts[-1], None)
    text = json.dumps(tree, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16], tree


def point_config(cfg, spec: SweepSpec, omega: float):
    """The configuration of the point at ω (reference and duration set)."""
    return cfg.with_overrides(
        {
            "pen_controller.reference.frequency": float(omega),
            "pen_controller.reference.amplitude": float(spec.amplitude),
            "pen_hand.duration": spec.duration_at(omega),
        }
    )


def point_name(omega: float) -> str:
    """File name of the point at ω in a sweep folder's ``points/``."""
    return f"omega_{omega:09.4f}.json"
