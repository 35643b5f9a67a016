"""The one loader of `config/*.yaml`, and :class:`Config`, a validated configuration (no rclpy).

The YAML file is the single source of values; the declarations of
:mod:`pen_common.core.sections` (through :mod:`pen_common.core.schema`) the single
source of *what a value may be* (type, unit, range, meaning).  One builder,
:func:`build_config`, makes every Config: :func:`load_config` (the file and its
``--set`` overrides), :meth:`Config.with_overrides` and the nodes, from their declared
ROS parameters (:func:`pen_common.ros.parameters.node_config`).  It checks each value
(:func:`~pen_common.core.spec.check_value`), computes the derived values
(:func:`derived_values`) and checks the rules between parameters (:func:`cross_check`),
so a bad file is refused the same way everywhere, before anything runs.  The cores read
typed sections of a Config (``cfg.sim``, ``cfg.controller``, ...: :mod:`pen_common.core.sections`).

Why this file is over 300 lines: the loader, the builder and :class:`Config` with its typed
views belong together; the declarations are in :mod:`pen_common.core.sections`, the value
checks in :mod:`pen_common.core.spec`.
"""

from __future__ import annotations

import copy
import difflib
import math
import os
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from pen_common.core import sections as typed
from pen_common.core.param_file import MAX_CONFIG_BYTES as MAX_CONFIG_BYTES
from pen_common.core.param_file import MAX_YAML_DEPTH as MAX_YAML_DEPTH
from pen_common.core.param_file import NoAliasLoader as NoAliasLoader
from pen_common.core.param_file import StrictLoader, read_config_text
from pen_common.core.schema import SCHEMA, SHARED, ConfigError, check_value
from pen_common.core.spec import parse_text
from pen_common.core.stability import MODES, step_bound


def _default_config() -> Path:
    """Where the parameter file is when none is named.

    In order: ``$PEN_HAND_CONFIG`` if set; ``config/pen_hand.yaml`` of the
    repository when this module runs from a source or editable tree (colcon
    ``--symlink-install`` too, since symlinks are resolved); else the copy
    pen_hand installs, ``share/pen_hand/config/pen_hand.yaml``, found through the
    ament index (a sourced colcon install) or under ``sys.prefix`` (a venv).
    Read once, at import.
    """
    env = os.environ.get("PEN_HAND_CONFIG")
    if env:
        return Path(env).expanduser()
    repo = Path(__file__).resolve().parents[4]
    if (repo / "config" / "pen_hand.yaml").is_file() and (repo / "src" / "pen_common").is_dir():
        return repo / "config" / "pen_hand.yaml"
    # the ament index, as ament_index_python reads it (a sourced colcon install), without importing ROS
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / "pen_hand").is_file():
            return Path(prefix) / "share" / "pen_hand" / "config" / "pen_hand.yaml"
    return Path(sys.prefix) / "share" / "pen_hand" / "config" / "pen_hand.yaml"


DEFAULT_CONFIG = _default_config()


def flatten_parameters(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A ``ros__parameters`` mapping as dotted names (as rcl reads nested keys); ConfigError for a name
    given twice, nested and dotted."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        for flat, leaf in (
            flatten_parameters(value, name + ".") if isinstance(value, Mapping) else {name: value}
        ).items():
            if flat in out:  # `pen.width:` beside `pen: {width:}`
                raise ConfigError(f"parameter '{flat}' given twice (once nested, once with a dotted key)")
            out[flat] = leaf
    return out


#: the smallest ε whose β the energy balance gives in double precision (see :func:`beta_from_restitution`)
RESTITUTION_MIN_DERIVED = 0.034
#: β of the shipped ε (config/pen_hand.yaml), exactly as :func:`solve_beta` gives it (tests/test_restitution.py
#: checks it bit for bit): a start-up on the shipped contact needs no scipy.optimize, whose import is 0.3 s of CPU
#: in each process that loads the configuration (the orchestrator and pen_sim, both before a run can start)
SHIPPED_BETA: Mapping[float, float] = MappingProxyType({0.2: 4.919166715790786})


def beta_from_restitution(eps: float) -> float:
    """Inverse restitution β that makes eq 2.2 return restitution ε.

    For ``F = k δ^a (1 + β δ̇/δ̇₋)`` the energy balance of one impact gives
    ``β (1 + ε) = ln((1 + β) / (1 - β ε))`` (docs/model.md, "A-beta").
    ε = 1 gives β = 0 (elastic); ε = 0.5 gives β ≈ 1.4317.

    The root lies just below 1/ε, at ``1 - β ε ≈ (1 + 1/ε) exp(-(1 + ε)/ε)``: 1e-12 at
    ε ≈ 0.0333, 1e-42 at ε = 0.01.  Below :data:`RESTITUTION_MIN_DERIVED` that gap is lost
    in double precision (β ε rounds to 1, where eq 2.2's force vanishes at any exit speed and
    its damping has no finite bound), so such an ε is refused with the limit in the message:
    a nearly plastic contact is given by its β instead (``beta_from_restitution: false``).
    """
    if not 0.0 < eps <= 1.0:
        raise ConfigError(f"parameter 'pen_sim.contact.restitution' = {eps!r}: out of range; allowed: > 0 and <= 1")
    if eps < RESTITUTION_MIN_DERIVED:
        raise ConfigError(
            f"parameter 'pen_sim.contact.restitution' = {eps!r}: too small to derive beta from "
            f"(the energy balance's root lies within 1e-12 of 1/epsilon, beyond double precision); allowed with "
            f"pen_sim.contact.beta_from_restitution: true: >= {RESTITUTION_MIN_DERIVED} and <= 1; for a "
            f"more plastic contact set beta_from_restitution: false and pen_sim.contact.inverse_restitution "
            f"(< 1/epsilon = {1.0 / eps:.6g})"
        )
    if eps >= 1.0 - 1e-12:
        return 0.0
    shipped = SHIPPED_BETA.get(eps)
    return shipped if shipped is not None else solve_beta(eps)


def solve_beta(eps: float) -> float:
    """The root β of the energy balance of :func:`beta_from_restitution` for ``RESTITUTION_MIN_DERIVED <= eps < 1``."""
    from scipy.optimize import brentq  # lazy: only for an ε not in SHIPPED_BETA; the nodes need no scipy

    def f(beta: float) -> float:
        return math.log1p(beta) - math.log1p(-beta * eps) - beta * (1.0 + eps)

    # f(0) = 0, f'(0) = 0, f''(0) = eps^2 - 1 < 0: f < 0 just above 0, and f -> +inf
    # as beta -> 1/eps, so the physical root is the one bracketed here.
    return brentq(f, 1e-6, (1.0 - 1e-12) / eps, xtol=1e-14, rtol=1e-14)


@dataclass
class Config:
    """A validated configuration: one flat ``{key: value}`` dict per section.

    Made by :func:`build_config` only.  ``node(name)`` gives what that node sees: the
    shared ``/**`` parameters merged with its own section.  ``derived`` holds the values
    :func:`derived_values` computes from the file (β of eq 2.2), never written back into it;
    the cores read them typed (``cfg.sim.beta``).
    """

    sections: dict[str, dict[str, Any]]
    source: str = "<dict>"
    derived: dict[str, Any] = field(default_factory=dict)

    # ---- typed, frozen views of the sections the cores read (pen_common.core.sections)
    def _typed(self, cls, section: str):
        key = (cls.__name__, section)
        cache = self.__dict__.setdefault("_typed_cache", {})
        if key not in cache:
            if section not in self.sections:
                raise KeyError(f"this configuration has no section '{section}' (it has {sorted(self.sections)})")
            cache[key] = typed.build(cls, self.node(section), derived=self.derived)
        return cache[key]

    @property
    def world(self) -> typed.World:
        """The shared ``/**`` parameters, typed."""
        return self._typed(typed.World, SHARED)

    @property
    def sim(self) -> typed.SimParams:
        """What ``pen_sim`` reads, typed."""
        return self._typed(typed.SimParams, "pen_sim")

    @property
    def sensors(self) -> typed.SensorParams:
        """What ``pen_sensors`` reads, typed."""
        return self._typed(typed.SensorParams, "pen_sensors")

    @property
    def estimator(self) -> typed.EstimatorParams:
        """What ``pen_estimator`` reads, typed."""
        return self._typed(typed.EstimatorParams, "pen_estimator")

    @property
    def controller(self) -> typed.ControllerParams:
        """What ``pen_controller`` reads, typed."""
        return self._typed(typed.ControllerParams, "pen_controller")

    @property
    def run(self) -> typed.RunParams:
        """What a run is (``pen_hand``), typed."""
        return self._typed(typed.RunParams, "pen_hand")

    def node(self, name: str) -> dict[str, Any]:
        """The flat parameters a node sees: the shared ``/**`` ones merged with its section's."""
        if name not in self.sections:
            raise KeyError(f"no section '{name}'; sections are {sorted(self.sections)}")
        merged = dict(self.sections[SHARED])
        if name != SHARED:
            merged.update(self.sections[name])
        return merged

    def get(self, key: str) -> Any:
        """Value of ``section.key`` or of a shared key."""
        section, name = resolve_key(key)
        return self.sections[section][name]

    def to_yaml_dict(self) -> dict[str, Any]:
        """The ROS ``node: ros__parameters:`` tree of this configuration."""
        out: dict[str, Any] = {}
        for section, flat in self.sections.items():
            tree: dict[str, Any] = {}
            for key, value in flat.items():
                node = tree
                parts = key.split(".")
                for p in parts[:-1]:
                    node = node.setdefault(p, {})
                node[parts[-1]] = value
            out[section] = {"ros__parameters": tree}
        return out

    def write(self, path: str | Path) -> None:
        """Write the configuration as a ROS 2 parameter file."""
        Path(path).write_text(yaml.safe_dump(self.to_yaml_dict(), sort_keys=False))

    def with_overrides(self, overrides: Iterable[str] | Mapping[str, Any]) -> Config:
        """A new configuration with ``overrides`` (``"key=value"`` strings or a typed mapping) applied,
        built and checked by :func:`build_config` (over the same sections as this one)."""
        sections = _apply_overrides(copy.deepcopy(self.sections), overrides)
        return build_config(sections, source=self.source, only=self.sections)


def resolve_key(key: str) -> tuple[str, str]:
    """Split ``pen_controller.reference.frequency`` (or an unambiguous suffix
    such as ``reference.frequency``) into (section, parameter)."""
    head, _, rest = key.partition(".")
    if head in SCHEMA and head != SHARED and rest in SCHEMA[head]:
        return head, rest
    if key in SCHEMA[SHARED]:
        return SHARED, key
    hits = [(s, key) for s in SCHEMA if key in SCHEMA[s]]
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        raise ConfigError(f"parameter '{key}' is ambiguous: give its section, one of {[h[0] for h in hits]}")
    raise ConfigError(f"unknown parameter '{key}'; {did_you_mean(key)}")


def all_keys() -> list[str]:
    """Every parameter's full dotted name (shared ones without a section)."""
    return [k if s == SHARED else f"{s}.{k}" for s, specs in SCHEMA.items() for k in specs]


def did_you_mean(key: str, section: str | None = None) -> str:
    """The end of an unknown-key message: the nearest known names, not all of them.

    Parameters
    ----------
    key : str
        The unknown name as given (``reference.frequncy``, ``pen_controller.reference.frequncy``).
    section : str, optional
        Look only in this section (a key of the parameter file's section).

    Returns
    -------
    str
        ``did you mean 'pen_controller.reference.frequency'?`` (the nearest names, up to three;
        a full name and its suffix without the section both match), or where every name is listed.
    """
    full = {}
    for s, specs in SCHEMA.items():
        if section is not None and s != section:
            continue
        for k in specs:
            name = k if s == SHARED else f"{s}.{k}"
            full[name] = name
            full.setdefault(k, name)  # the suffix a --set may give
    scored = sorted(((difflib.SequenceMatcher(None, key, k).ratio(), k) for k in full), reverse=True)
    best = scored[0][0] if scored else 0.0
    hits: list[str] = []
    for ratio, match in scored:
        # close enough, and about as close as the best (one typo: one name, not a list)
        if ratio < 0.6 or ratio < best - 0.05:
            break
        if full[match] not in hits:
            hits.append(full[match])
    if hits:
        return "did you mean " + " or ".join(f"'{h}'" for h in hits[:3]) + "?"
    return "every parameter is in config/pen_hand.yaml and docs/reference/parameters.md"


def parse_overrides(overrides: Iterable[str] | Mapping[str, Any]) -> dict[tuple[str, str], Any]:
    """Overrides as ``{(section, key): value}``, each ``"key=value"`` text read as its parameter's type.

    The one place a ``--set`` string becomes a value (:func:`pen_common.core.spec.parse_text`):
    a mapping's values are taken as they are (already typed), and everything is checked by
    :func:`build_config` as the file's values are.
    """
    items = overrides.items() if isinstance(overrides, Mapping) else [_split_override(o) for o in overrides]
    out: dict[tuple[str, str], Any] = {}
    for key, value in items:
        section, name = resolve_key(key)
        if isinstance(value, str) and not isinstance(overrides, Mapping):
            value = parse_text(key, value, SCHEMA[section][name], loader=StrictLoader)
        out[(section, name)] = value
    return out


def _apply_overrides(sections: dict[str, dict[str, Any]], overrides) -> dict[str, dict[str, Any]]:
    for (section, name), value in parse_overrides(overrides).items():
        sections.setdefault(section, {})[name] = value
    return sections


def _split_override(text: str) -> tuple[str, str]:
    key, eq, value = text.partition("=")
    if not eq or not key.strip():
        raise ConfigError(f"override '{text}': expected key=value")
    return key.strip(), value.strip()


def build_config(
    given: Mapping[str, Mapping[str, Any]], source: str = "<dict>", only: Iterable[str] | None = None
) -> Config:
    """The one builder of a :class:`Config`: every value checked against :data:`SCHEMA`,
    the derived values computed (:func:`derived_values`), the rules between parameters
    checked (:func:`cross_check`).

    Parameters
    ----------
    given : mapping
        ``{section: {dotted key: value}}``, values as read (the YAML's, typed overrides').
    source : str
        Where the values come from (the start of every error message).
    only : iterable of str, optional
        The sections to build (a node's: ``/**`` and its own); default every section.

    Raises
    ------
    ConfigError
        Naming the parameter, its value and what is allowed.
    """
    wanted = tuple(SCHEMA) if only is None else tuple(only)
    unknown_sections = set(given) - set(wanted)
    if unknown_sections:
        raise ConfigError(f"{source}: unknown section(s) {sorted(unknown_sections)}; allowed: {list(wanted)}")
    out: dict[str, dict[str, Any]] = {}
    for section in wanted:
        specs = SCHEMA[section]
        values = dict(given.get(section, {}))
        for key in values:
            if key not in specs:
                where = key if section == SHARED else f"{section}.{key}"
                raise ConfigError(
                    f"{source}: unknown parameter '{where}' = {values[key]!r}; {did_you_mean(key, section)}"
                )
        flat = {}
        for key, spec in specs.items():
            if key not in values:
                where = key if section == SHARED else f"{section}.{key}"
                raise ConfigError(f"{source}: missing parameter '{where}'; allowed: {spec.allowed()}")
            flat[key] = check_value(section, key, values[key], spec)
        out[section] = flat
    check_periods(out[SHARED])
    cfg = Config(out, source=source, derived=dict(derived_values(out)))
    cross_check(cfg)
    return cfg


def validate(sections: Mapping[str, Mapping[str, Any]], source: str = "<dict>") -> Config:
    """Every section built and checked (:func:`build_config` of all of them)."""
    return build_config(sections, source)


def _is_multiple(big: float, small: float) -> bool:
    n = round(big / small)
    return n >= 1 and abs(n * small - big) <= 1e-9 * big


def steps_per(period: float, step: float) -> int:
    """Whole number of ``step`` in ``period`` (validated by :func:`validate`)."""
    return int(round(period / step))


def check_periods(shared: Mapping[str, Any]) -> None:
    """The rules between the shared parameters (periods, the pen's ends); ConfigError naming the one broken."""
    dt, ts, tc = shared["timing.physics_step"], shared["timing.sensor_period"], shared["timing.control_period"]
    if ts < dt:
        raise ConfigError(
            f"parameter 'timing.sensor_period' = {ts!r}: the sensor rate is above the physics rate; "
            f"allowed: a whole multiple of timing.physics_step = {dt!r}"
        )
    if not _is_multiple(ts, dt):
        raise ConfigError(
            f"parameter 'timing.sensor_period' = {ts!r}: not a whole number of physics steps; "
            f"allowed: a whole multiple of timing.physics_step = {dt!r}"
        )
    rho, w = shared["pen.end_radius"], shared["pen.width"]
    if rho > 0.5 * w:
        raise ConfigError(
            f"parameter 'pen.end_radius' = {rho!r}: more than half the pen's width w = {w!r}; "
            f"allowed: 0 (flat ends) to w/2 = {0.5 * w!r} (hemispherical caps) [A-pen-ends]"
        )
    if not _is_multiple(tc, ts):
        raise ConfigError(
            f"parameter 'timing.control_period' = {tc!r}: not a whole number of sensor periods; "
            f"allowed: a whole multiple of timing.sensor_period = {ts!r}"
        )


def derived_values(sections: Mapping[str, Mapping[str, Any]]) -> Mapping[str, float]:
    """The values computed from the parameters, by dotted name (``Config.derived``).

    ``contact.beta``: β of eq 2.2, from ε by the energy balance
    (:func:`beta_from_restitution`) or ``pen_sim.contact.inverse_restitution`` as given.
    Empty without a ``pen_sim`` section (a node's own Config holds ``/**`` and its section).

    Raises
    ------
    ConfigError
        ε too small to derive β from.
    """
    sim = sections.get("pen_sim")
    if sim is None:
        return {}
    if sim["contact.beta_from_restitution"]:
        return {"contact.beta": beta_from_restitution(sim["contact.restitution"])}
    return {"contact.beta": sim["contact.inverse_restitution"]}


def check_duration(duration) -> float:
    """``duration`` [s] of a run as a float, or ConfigError naming it (here, not beside the in-process run: the
    graph's orchestrator checks it without importing the plant's kernels and numba)."""
    hi = SCHEMA["pen_hand"]["duration"].hi  # the declaration's bound (pen_hand.duration)
    assert hi is not None
    try:
        value = float(duration)
    except (TypeError, ValueError):
        raise ConfigError(
            f"parameter 'duration' = {duration!r}: not a number; allowed: > 0 and <= {hi:g} [s]"
        ) from None
    if not math.isfinite(value) or value <= 0.0 or value > hi:
        raise ConfigError(
            f"parameter 'duration' = {duration!r}: out of range; allowed: a finite number > 0 and <= {hi:g} [s]"
        )
    return value


#: the physics kernel's speed on this machine: steps per second of wall time, the fast end of
#: ``benchmarks/plant_speed.py`` (its realtime_factor 76-116 x at 2.5e-5 s per step: 3-4.6e6 steps/s)
PHYSICS_STEPS_PER_S = 4.6e6
#: a configuration whose physics alone would take longer than this per run is refused [s]
MAX_RUN_WALL_S = 600.0


def estimated_wall_s(duration: float, physics_step: float) -> float:
    """The least wall time [s] the physics of a ``duration`` run takes at ``physics_step``
    (:data:`PHYSICS_STEPS_PER_S`; the graph and the sensing add to it)."""
    return duration / physics_step / PHYSICS_STEPS_PER_S


def cross_check(cfg: Config) -> None:
    """The rules between parameters (periods, friction coefficients, β, the integrator's
    stability bound, the run's estimated wall time); checks only.

    Raises
    ------
    ConfigError
        Naming the parameter that breaks a rule and what is allowed.
    """
    # a node's own Config holds only "/**" and its section (pen_common.ros.parameters.node_config):
    # the pen_sim rules below then apply only where pen_sim is present
    check_periods(cfg.sections[SHARED])
    world = cfg.world
    dt = world.timing.physics_step
    if "pen_hand" in cfg.sections:
        duration = cfg.run.duration
        wall = estimated_wall_s(duration, dt)
        if wall > MAX_RUN_WALL_S:
            smallest = duration / (MAX_RUN_WALL_S * PHYSICS_STEPS_PER_S)
            raise ConfigError(
                f"parameter 'timing.physics_step' = {dt!r}: {duration:g} s of simulated time take "
                f"{duration / dt:.3g} steps, at least {wall:.3g} s ({wall / 3600:.2g} h) of wall time at the plant's "
                f"{PHYSICS_STEPS_PER_S:.3g} steps/s (benchmarks/plant_speed.py); allowed: a run of at most "
                f"{MAX_RUN_WALL_S:g} s of physics, here timing.physics_step >= {smallest:.3g} s "
                f"(or a shorter pen_hand.duration)"
            )
    if "pen_sim" not in cfg.sections:
        return
    sim = cfg.sim
    mu_s, mu_d = sim.friction.mu_static, sim.friction.mu_dynamic
    if mu_s < mu_d:
        raise ConfigError(
            f"parameter 'pen_sim.friction.mu_static' = {mu_s!r}: below mu_dynamic = {mu_d!r}; "
            f"allowed: mu_static >= pen_sim.friction.mu_dynamic"
        )
    eps, beta = sim.contact.restitution, sim.beta
    if not sim.contact.beta_from_restitution and beta * eps >= 1.0:
        raise ConfigError(
            f"parameter 'pen_sim.contact.inverse_restitution' = {beta!r}: beta*epsilon = "
            f"{beta * eps:g} >= 1 makes eq 2.2 negative; allowed: < 1/epsilon = {1 / eps:g}"
        )
    # the integrator's stability bound (pen_common.core.stability; docs/model.md, "Integrator stability")
    bound, mode = step_bound(world, sim)
    if dt > bound:
        raise ConfigError(
            f"parameter 'timing.physics_step' = {dt!r}: above the integrator's stability bound {bound:.3g} s "
            f"that these parameters imply ({mode} mode: {MODES[mode]}; "
            f"docs/model.md, 'Integrator stability'); allowed: <= {bound:.3g} s and a divisor of "
            f"timing.sensor_period"
        )


def load_config(path: str | Path | None = None, overrides: Iterable[str] | Mapping[str, Any] = ()) -> Config:
    """Read, override and validate a parameter file.

    Parameters
    ----------
    path : path-like, optional
        A ROS 2 parameter YAML (``node: ros__parameters:``); default
        ``config/pen_hand.yaml`` of this repository.
    overrides : iterable of "key=value" or mapping
        Applied before validation; keys as in :func:`resolve_key`.

    Raises
    ------
    ConfigError
        File missing or unreadable, or any parameter invalid.
    """
    path = Path(path) if path is not None else DEFAULT_CONFIG
    text = read_config_text(path)
    try:
        tree = yaml.load(text, Loader=StrictLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file '{path}' is not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(tree, Mapping):
        raise ConfigError(f"config file '{path}': expected a mapping of node names, got {type(tree).__name__}")
    sections: dict[str, dict[str, Any]] = {}
    for section, body in tree.items():
        if not isinstance(body, Mapping) or set(body) != {"ros__parameters"}:
            raise ConfigError(f"config file '{path}': section '{section}' must hold exactly 'ros__parameters:'")
        params = body["ros__parameters"] or {}
        if not isinstance(params, Mapping):
            raise ConfigError(f"config file '{path}': '{section}.ros__parameters' must be a mapping")
        sections[section] = flatten_parameters(params)
    sections = _apply_overrides(sections, overrides)
    return build_config(sections, source=str(path))
