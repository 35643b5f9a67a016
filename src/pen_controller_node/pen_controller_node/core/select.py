"""The controller a configuration asks for (``pen_controller.kind``), as a plain object (no rclpy).

Every controller has the same interface, the one the in-process loop and the
``pen_controller`` node call::

    controller.update(perception, estimate, now_ns) -> Command   # once per sensor period
    controller.reference(t) -> (q_r, q̇_r)
    controller.reset()
    controller.notes() -> {name: int}   # optional: inner state the node logs per sample
"""

from __future__ import annotations

from typing import Protocol

from pen_common.core.params import Config
from pen_common.core.records import Command, Estimate, Perception
from pen_common.core.schema import CONTROLLER_KINDS
from pen_controller_node.core.controller import ImpedanceController

__all__ = ["Controller", "make_controller", "changed_live", "KINDS"]


class Controller(Protocol):
    """What the loop needs of a controller."""

    kind: str

    def reset(self) -> None: ...

    def reference(self, t: float) -> tuple[float, float]: ...

    def update(self, perception: Perception, estimate: Estimate, now_ns: int) -> Command: ...

    # optional, so not declared here: ``notes() -> dict[str, int]`` (the node logs it per sample)


#: the selectable kinds: the schema's ``pen_controller.kind`` choices, the one list of them
KINDS = CONTROLLER_KINDS


def make_controller(cfg: Config) -> Controller:
    """The controller of ``cfg.controller.kind`` built from ``cfg``."""
    kind = cfg.controller.kind
    if kind == "predictive":
        # lazy: only the predictive controller loads its numba forward model
        from pen_controller_node.core.predictive import PredictiveController

        return PredictiveController(cfg)
    return ImpedanceController(cfg)


def changed_live(old: Controller, cfg: Config, t: float) -> Controller:
    """The controller of ``cfg`` (a live change of ``old``'s configuration at time ``t`` [s]) that goes on from
    ``old``: its state kept (``STATE``: the held command, the filters, the command history), and the reference's
    phase too, q_r = A sin(ωt + φ) with ωt + φ at ``t`` as before.  Rebuilt from scratch, a change of ω from 19 to
    18 rad/s at 1.5 s moved q_r by 0.69 rad in one tick, and every change wiped the predictive controller's
    history (found by a review)."""
    new = make_controller(cfg)
    if new.kind != old.kind:
        return new  # a kind is never changed live (read at start-up); a new one starts fresh
    for name in getattr(old, "STATE", ()):
        setattr(new, name, getattr(old, name))
    new.phase = old.frequency * t + old.phase - new.frequency * t  # type: ignore[attr-defined]
    return new
