"""The plant: pen between two round fingertips on prismatic joints on a
rotating wrist (study section 2), as a plain Python object over the numba
kernel.  No rclpy import: the same object runs in-process and behind
``pen_sim`` (the ROS node).

Why this file is over 300 lines: :class:`Plant` is one class over the kernel; the parameter packing and state names beside it are its own.
"""

from __future__ import annotations

import math
import operator

import numpy as np

from pen_common.core.latency import LatencyLine
from pen_common.core.params import Config, ConfigError, steps_per
from pen_common.core.records import Command, ContactTruth, PlantTruth
from pen_common.core.validate import InvalidMessage, check_efforts
from pen_sim_node.core import kernel as K


def record_columns(rows: np.ndarray) -> dict[str, np.ndarray]:
    """Kernel record rows (n, ``kernel.NREC``) as ``{column name: array}`` (``kernel.REC_COLUMNS``; copies)."""
    return {name: rows[:, j].copy() for j, name in enumerate(K.REC_COLUMNS)}


#: a lost pen moving faster than this [m/s], or found farther than this [m] from the wrist axis, ran away
#: numerically (a pen flung by the hand leaves at about 1 m/s and is found lost within 80 mm)
RUNAWAY_SPEED = 100.0
RUNAWAY_DISTANCE = 1.0


#: the kernel's contact output columns of :class:`ContactTruth`'s fields after ``active`` and
#: ``sticking``, in the dataclass's order (its positional arguments)
_contact_values = operator.itemgetter(
    K.CO_FN,
    K.CO_FT,
    K.CO_DELTA,
    K.CO_DELTA_RATE,
    K.CO_SLIP,
    K.CO_SPRING,
    K.CO_S,
    K.CO_ALPHA,
    K.CO_ALPHA_RATE,
    K.CO_FX,
    K.CO_FY,
)


class PlantFault(RuntimeError):
    """The simulation cannot go on (a state turned non-finite)."""


def pack_params(cfg: Config) -> np.ndarray:
    """Parameter vector of the kernel (``kernel.P_*`` layout) from a validated configuration."""
    s = cfg.sim
    w, c, f, servo = s.world, s.contact, s.friction, s.hand.servo
    P = np.zeros(K.NP)
    P[K.P_DT] = w.timing.physics_step
    P[K.P_G] = w.gravity
    P[K.P_PEN_L] = w.pen.length
    P[K.P_PEN_W] = w.pen.width
    P[K.P_PEN_M] = w.pen.mass
    P[K.P_PEN_I] = w.pen.inertia
    P[K.P_FIN_M] = w.finger.mass
    P[K.P_FIN_I] = w.finger.inertia
    P[K.P_TIP_R] = w.finger.tip_radius
    P[K.P_BASE_I] = w.base.inertia
    P[K.P_K] = c.stiffness
    P[K.P_A] = c.exponent
    P[K.P_EPS] = c.restitution
    P[K.P_BETA] = s.beta
    P[K.P_VFLOOR] = c.approach_speed_floor
    P[K.P_FRICTION] = 1.0 if f.enabled else 0.0
    P[K.P_MUS] = f.mu_static
    P[K.P_MUD] = f.mu_dynamic
    P[K.P_KS] = f.stick_stiffness
    P[K.P_ETA] = f.stick_damping
    P[K.P_GAMMA] = f.smoothing
    P[K.P_EXPMAX] = f.damping_exponent_max
    P[K.P_VLIM] = f.stick_velocity
    P[K.P_LOCKED] = 1.0 if s.hand.locked else 0.0
    P[K.P_KPF] = servo.center_stiffness
    P[K.P_KDF] = servo.center_damping
    P[K.P_KVF] = servo.finger_damping
    P[K.P_RREF] = servo.center_ref
    P[K.P_END_R] = w.pen.end_radius
    P[K.P_LOCATE] = 1.0 if w.timing.locate_events else 0.0
    P[K.P_MEMORY] = K.MEMORY_PER_COMPRESSION if c.approach_speed_memory == "per_compression" else K.MEMORY_PER_EVENT
    P[K.P_RESTICK] = K.RESTICK_AT_ONCE if f.restick == "at_once" else K.RESTICK_AFTER_REVERSAL
    return P


_STATE_NAMES = (
    "pen x",
    "pen y",
    "pen angle q",
    "pen vx",
    "pen vy",
    "pen rate dq/dt",
    "wrist angle theta",
    "upper finger r",
    "lower finger r'",
    "wrist rate",
    "upper finger rate",
    "lower finger rate",
)


class Plant:
    """The simulated hand and pen.

    Parameters
    ----------
    cfg : Config
        Validated configuration (:func:`pen_common.core.params.load_config`).
    record_every : int, optional
        Keep one row of the full state every this many physics steps
        (0: keep nothing); rows are in :attr:`record`.
    """

    def __init__(self, cfg: Config, record_every: int = 0, record_capacity: int = 0):
        self.cfg = cfg
        s = cfg.sim
        self.P = pack_params(cfg)
        self.dt = s.world.timing.physics_step
        self.dt_ns = int(round(self.dt * 1e9))
        if abs(self.dt_ns * 1e-9 - self.dt) > 1e-15:
            # time is counted in integer nanoseconds (ROS stamps); refuse a step that is not
            raise ConfigError(
                f"parameter 'timing.physics_step' = {self.dt!r}: not a whole number of "
                f"nanoseconds; allowed: a multiple of 1e-9 s"
            )
        self.steps_per_sample = steps_per(s.world.timing.sensor_period, self.dt)
        window = max(1, int(round(s.hand.command_playout_window / s.world.timing.sensor_period)))
        limit = cfg.sim.hand.effort_limit
        self.effort_limits = (limit.wrist, limit.finger, limit.finger)
        self.command_line: LatencyLine[Command] = LatencyLine(
            s.hand.command_delay,
            initial=Command(0.0, 0.0, 0.0, 0),
            playout=s.hand.command_playout,
            window=window,
            quantile=s.hand.command_playout_quantile,
        )
        self.max_distance = s.lost.max_distance
        self.max_no_contact = s.lost.max_no_contact_time
        self.record_every = int(record_every)
        self.rec = np.zeros((max(record_capacity, 0), K.NREC)) if record_every > 0 else np.zeros((0, K.NREC))
        self.rec_rows = 0
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        init = self.cfg.sim.initial
        self.y, self.cm, self.co, self.aux = K.new_arrays()
        self.work = K.new_work()
        self.y[K.X] = init.pen_x
        self.y[K.Y] = init.pen_y
        self.y[K.Q] = init.pen_angle
        self.y[K.TH] = init.wrist_angle
        self.y[K.RU] = init.finger_upper
        self.y[K.RL] = init.finger_lower
        self.steps = 0
        self.rec_rows = 0
        self.command_line.reset()
        self.applied_command = self.command_line.initial
        self.applied = np.zeros(3)
        # the last command the hand accepted (held on a refusal)
        self.last_sent: Command = self.command_line.initial or Command(0.0, 0.0, 0.0, 0)
        self.commands_refused = 0  # beyond the hand's effort limit or non-finite: held instead [A-effort-limit]
        self.command_ages_ns: list[int] = []  # per sensor period advanced: its age when applied
        # contact outputs at t = 0 (no force has acted yet)
        self._refresh_contacts_at_rest()

    def _refresh_contacts_at_rest(self) -> None:
        # evaluate contact geometry for t = 0 without advancing the state
        self._P_now = self.P.copy()
        self._P_now[K.P_DT] = 0.0
        self._co_now = np.zeros_like(self.co)
        self._aux_now = np.zeros_like(self.aux)
        y, cm, aux = self.y.copy(), self.cm.copy(), self.aux.copy()
        K.advance(y, cm, self.co, aux, self._P_now, np.zeros(3), 0.0, 1, self.rec, 0, 0, self.work)

    def _evaluate_now(self):
        """Contact forces, geometry and efforts *at the current state*.

        The kernel's own outputs belong to the start of the last step (they are
        the forces that moved the state to now); sensing must see the contacts
        of the same instant as the joint positions, so they are evaluated again
        here with a zero step on copies (the state and memory are untouched)."""
        self._aux_now[:] = self.aux
        K.advance(
            self.y.copy(),
            self.cm.copy(),
            self._co_now,
            self._aux_now,
            self._P_now,
            self.applied,
            self.steps * self.dt_ns * 1e-9,  # self.t, without the two property calls (per sample)
            1,
            self.rec,
            0,
            0,
            self.work,
        )
        return self._co_now, self._aux_now

    @property
    def t_ns(self) -> int:
        return self.steps * self.dt_ns

    @property
    def t(self) -> float:
        return self.t_ns * 1e-9

    # ---------------------------------------------------------------- stepping
    def set_command(self, command: Command) -> None:
        """Send ``command`` to the hand now; apply what has arrived (after the motor delay).

        Called once per sensor period.  The applied command's age (now minus
        the tick it stands for) is kept in :attr:`command_ages_ns`.  A command
        the hand's driver refuses (:func:`pen_common.core.validate.check_efforts`:
        non-finite, or beyond ``pen_sim.hand.effort_limit``) is counted in
        :attr:`commands_refused` and the last accepted one is sent again in its
        place, as the graph's ``pen_sim`` does with a refused message.
        """
        lim = self.effort_limits
        if not (
            abs(command.wrist_torque) <= lim[0]
            and abs(command.finger_upper_force) <= lim[1]
            and abs(command.finger_lower_force) <= lim[2]
        ):
            # check_efforts's own first test, done here for the common case (finite, within the
            # limits: NaN fails every comparison); anything else is judged by check_efforts
            try:
                check_efforts(command.as_list(), lim)
            except InvalidMessage:
                self.commands_refused += 1
                command = self.last_sent.answering(command.t_ns)
        self.last_sent = command
        applied, _ = self.command_line.send(command)
        self.applied_command = applied
        # in place: the kernel reads this array (no new one per command)
        self.applied[0] = applied.wrist_torque
        self.applied[1] = applied.finger_upper_force
        self.applied[2] = applied.finger_lower_force
        self.command_ages_ns.append(self.steps * self.dt_ns - applied.t_ns)

    def apply_between_samples(self, command: Command) -> None:
        """Apply ``command`` from the next physics step on, within the sensor period.

        For ``pen_controller.manipulation.rate: continuous`` (docs/model.md [A-readings]):
        the command goes to the joints at once, not through the motor latency line (the
        in-process runner allows that rate only without a motor delay) and counts no age;
        one the hand's driver refuses is counted and not applied (the last one stays).
        """
        try:
            check_efforts(command.as_list(), self.effort_limits)
        except InvalidMessage:
            self.commands_refused += 1
            return
        self.applied[0] = command.wrist_torque
        self.applied[1] = command.finger_upper_force
        self.applied[2] = command.finger_lower_force

    def advance(self, n_steps: int) -> None:
        """Advance ``n_steps`` physics steps under the applied command.

        Raises
        ------
        PlantFault
            If the state turns non-finite, naming the time and the quantity.
        """
        status, done, self.rec_rows = K.advance(
            self.y,
            self.cm,
            self.co,
            self.aux,
            self.P,
            self.applied,
            self.steps * self.dt_ns * 1e-9,  # self.t
            n_steps,
            self.rec,
            self.record_every,
            self.rec_rows,
            self.work,
        )
        self.steps += done
        if status != K.STATUS_OK:
            bad = [name for name, v in zip(_STATE_NAMES, self.y) if not np.isfinite(v)]
            self.steps += 1
            raise PlantFault(f"state turned non-finite at t = {self.t:.6f} s: {', '.join(bad)}")

    def step_sample(self, command: Command | None = None) -> PlantTruth:
        """Apply ``command`` (if given) and advance one sensor period."""
        if command is not None:
            self.set_command(command)
        self.advance(self.steps_per_sample)
        return self.truth()

    # ----------------------------------------------------------------- output
    def truth(self) -> PlantTruth:
        """The full state at :attr:`t_ns`, contact quantities of the same instant."""
        co, aux = self._evaluate_now()
        # one conversion of each array to Python floats (the same values as float() of each
        # element; element by element cost most of a sample's Python time)
        y = self.y.tolist()
        a = aux.tolist()
        contacts = tuple(
            ContactTruth(bool(c[K.CO_ACTIVE]), bool(c[K.CO_STICK]), *_contact_values(c)) for c in co.tolist()
        )
        return PlantTruth(
            self.steps * self.dt_ns,
            y[K.X],
            y[K.Y],
            y[K.Q],
            y[K.VX],
            y[K.VY],
            y[K.VQ],
            a[K.AUX_QACC],
            y[K.TH],
            y[K.RU],
            y[K.RL],
            y[K.VTH],
            y[K.VRU],
            y[K.VRL],
            a[K.AUX_TORQUE],
            a[K.AUX_FU],
            a[K.AUX_FL],
            contacts,  # type: ignore[arg-type]  # two: the kernel's rows of the upper and lower contact
        )

    def lost_reason(self) -> str | None:
        """Why the pen counts as lost (docs/model.md, "Lost"), or None."""
        y = self.y
        dist = math.hypot(y[K.X], y[K.Y])
        if dist > self.max_distance:
            why = f"pen centre {dist * 1e3:.1f} mm from the wrist axis (> {self.max_distance * 1e3:g} mm)"
            speed = float(np.hypot(self.y[K.VX], self.y[K.VY]))
            if speed > RUNAWAY_SPEED or dist > RUNAWAY_DISTANCE:
                why += (
                    f"; the state ran away numerically, not physically: the pen moves at {speed:.3g} m/s, "
                    f"which no force of this hand gives it; the physics step is too coarse for these parameters "
                    f"(docs/model.md, 'Integrator stability')"
                )
            return why
        if not self.steps:
            return None
        since = self.steps * self.dt_ns * 1e-9 - float(self.aux[K.AUX_T_LAST_CONTACT])
        if since > self.max_no_contact:
            return f"no fingertip touched the pen for {since:.3f} s (> {self.max_no_contact:g} s)"
        return None

    def contact_switches(self) -> int:
        """Every mode switch of both contacts so far: begin, end, sliding → adhesion, adhesion → sliding."""
        return int(self.cm[:, K.CM_SWITCHES].sum())

    def recorded(self) -> np.ndarray:
        """Recorded rows so far (columns: ``kernel.REC_COLUMNS``)."""
        return self.rec[: self.rec_rows]

    def recorded_columns(self) -> dict[str, np.ndarray]:
        """Recorded rows so far, one array per named column (:func:`record_columns`)."""
        return record_columns(self.recorded())

    def energy(self) -> float:
        """Mechanical energy of the pen [J]: kinetic + gravitational + elastic
        contact energy k δ^(a+1)/(a+1) of each active contact (conservative part)."""
        y, P = self.y, self.P
        e = 0.5 * P[K.P_PEN_M] * (y[K.VX] ** 2 + y[K.VY] ** 2) + 0.5 * P[K.P_PEN_I] * y[K.VQ] ** 2
        e += P[K.P_PEN_M] * P[K.P_G] * y[K.Y]
        for i in range(2):
            d = self.co[i, K.CO_DELTA]
            if self.co[i, K.CO_ACTIVE] and d > 0:
                e += P[K.P_K] * d ** (P[K.P_A] + 1) / (P[K.P_A] + 1)
        return float(e)
