"""Sensorimotor delay tolerance (study §7.2, issue 9): the largest delay at which a controller keeps the pen.

A total delay of n sensor periods is split half inbound (sensory:
``pen_sensors.delay_samples`` = n // 2) and half outbound (motor:
``pen_sim.hand.command_delay_samples`` = n - n // 2).  Jitter on top is drawn
per sample, uniformly from 0..J extra periods, independently on each channel
(so ``jitter_ms = 30`` adds 0-30 ms to the sensory and 0-30 ms to the motor
side) [A-jitter].  A delay is *tolerated* when the pen is kept for the whole
run; the *critical delay* is the largest total delay up to which every delay
of the scan (0, 1, 2, ... periods) is tolerated — the first loss ends the scan,
so a lucky larger delay beyond a loss does not count.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from tqdm import tqdm

from pen_hand.core.inprocess import run
from pen_lab.core.executor import Backend, executor
from pen_lab.core.experiments.defaults import DELAY_DURATION, DELAY_OMEGAS, JITTER_MS

__all__ = [
    "DELAY_DURATION",
    "DELAY_OMEGAS",
    "JITTER_MS",
    "delay_overrides",
    "kept_with_delay",
    "DelayScan",
    "critical_delay",
    "critical_delays",
]


def delay_overrides(total_samples: int, jitter_samples: int = 0, seed: int = 0) -> dict:
    """Config overrides for ``total_samples`` periods of delay, half in and half out, plus jitter."""
    inbound = total_samples // 2
    out: dict[str, int | str] = {
        "pen_sensors.delay_samples": inbound,
        "pen_sim.hand.command_delay_samples": total_samples - inbound,
    }
    if jitter_samples > 0:
        out.update(
            {
                "pen_sensors.delay_jitter": "uniform",
                "pen_sensors.delay_jitter_max_samples": jitter_samples,
                "pen_sensors.delay_seed": 1 + 2 * seed,
                "pen_sim.hand.command_delay_jitter": "uniform",
                "pen_sim.hand.command_delay_jitter_max_samples": jitter_samples,
                "pen_sim.hand.command_delay_seed": 2 + 2 * seed,
            }
        )
    return out


def kept_with_delay(
    cfg, total_samples: int, jitter_samples: int = 0, duration: float = DELAY_DURATION, seed: int = 0
) -> dict:
    """One trial: is the pen kept for ``duration`` s with that delay? (a worker task)."""
    s = run(
        cfg.with_overrides(delay_overrides(total_samples, jitter_samples, seed)), duration=duration, record_rate_hz=None
    ).summary()
    return {
        "total_samples": total_samples,
        "kept": not (s["pen_lost"] or s["fault"]),
        "t_lost": s["t_lost"],
        "q_max": s["q_max"],
        "theta_max": s["theta_max"],
        "command_age_ms_p99": s["command_age_ms_p99"],
    }


@dataclass
class DelayScan:
    """The scan of one controller at one ω (delays in ms; ``critical_ms`` None: lost without delay)."""

    kind: str
    omega: float
    jitter_ms: float
    critical_ms: float | None
    first_lost_ms: float | None
    trials: list

    def to_dict(self) -> dict:
        """JSON-ready."""
        return asdict(self)


def critical_delay(
    cfg,
    *,
    max_ms: float = 250.0,
    jitter_ms: float = 0.0,
    duration: float = DELAY_DURATION,
    jobs: int | Backend | None = 1,
    seed: int = 0,
) -> DelayScan:
    """Scan 0, 1, 2, ... sensor periods of total delay up to ``max_ms`` until the pen is first lost.

    With ``jobs`` > 1 the trials run in parallel batches of ``jobs`` (a batch
    past the first loss is wasted work, not a different answer); ``jobs`` may
    be a :class:`~pen_lab.core.executor.Backend` (batches of its workers).
    """
    period_ms = cfg.world.timing.sensor_period * 1e3
    n_max = int(round(max_ms / period_ms))
    jitter = int(round(jitter_ms / period_ms))
    trials: list = []
    first_lost = None
    with executor(jobs) as ex:
        batch = max(1, ex.workers)
        for start in range(0, n_max + 1, batch):
            ns = list(range(start, min(start + batch, n_max + 1)))
            results = ex.map(kept_with_delay, [(cfg, n, jitter, duration, seed) for n in ns])
            trials += results
            lost = [r["total_samples"] for r in results if not r["kept"]]
            if lost:
                first_lost = min(lost)
                break
    trials = [t for t in trials if first_lost is None or t["total_samples"] <= first_lost]
    critical = None if first_lost == 0 else (n_max if first_lost is None else first_lost - 1) * period_ms
    c = cfg.controller
    return DelayScan(
        c.kind,
        c.reference.frequency,
        jitter_ms,
        critical,
        None if first_lost is None else first_lost * period_ms,
        trials,
    )


def critical_delays(
    cfg,
    kinds,
    omegas,
    *,
    jitter_ms: float = 0.0,
    max_ms: float = 250.0,
    duration: float = DELAY_DURATION,
    jobs: int | Backend | None = None,
    progress: bool = False,
) -> list:
    """:func:`critical_delay` for every controller kind and ω, the scans in parallel
    (``jobs``: local processes or a :class:`~pen_lab.core.executor.Backend`)."""
    tasks = [
        (cfg.with_overrides({"pen_controller.kind": k, "pen_controller.reference.frequency": float(w)}),)
        for k in kinds
        for w in omegas
    ]
    bar = None
    if progress:
        bar = tqdm(total=len(tasks), unit="scan", desc=f"delay scans (jitter {jitter_ms:g} ms)")
    out: list = [None] * len(tasks)
    with executor(jobs, tasks=len(tasks)) as ex:
        for i, scan in ex.imap_unordered(_scan_task, [(t[0], max_ms, jitter_ms, duration) for t in tasks]):
            out[i] = scan
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return out


def _scan_task(cfg, max_ms, jitter_ms, duration) -> DelayScan:
    return critical_delay(cfg, max_ms=max_ms, jitter_ms=jitter_ms, duration=duration, jobs=1)
