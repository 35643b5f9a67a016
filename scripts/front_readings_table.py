"""The readings search's findings per reading of eq 5.10, from an exported front summary (runs nothing).

    python scripts/front_readings_table.py docs/report/front_readings/front_summary.json

Prints the search's size, one row per reading (sets, held through 4-25 rad/s,
the most claims reproduced together, the best set by the rule and its claim
vector on the scoring grid, the claim pairs that exclude each other, where
the held sets' q_max peaks) and the named sets measured in full with their
robustness; and, from the ``results.jsonl.gz`` beside the summary, the
collocated reading's sets as wrist servos (bandwidth and damping ratio) and
the servo reading's sets on a map of their (ω_w, ζ), with the sets that
reproduce the most claims together.
The summary is written by
``pen-hand calibrate --out runs/front-readings --export docs/report/front_readings``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

CLAIMS = "abcdef"


def _pairs(ps) -> str:
    return " ".join(f"{p[0]}{p[1]}" for p in ps) if ps else "none"


def _score(v) -> str:
    return "-" if v is None or not math.isfinite(float(v)) else f"{float(v):.2f}"


def main(argv=None) -> int:
    """Print the tables of ``argv``'s summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", nargs="?", default="docs/report/front_readings/front_summary.json")
    s = json.loads(Path(ap.parse_args(argv).summary).read_text())
    kinds = s.get("by_kind", {})
    print(
        f"{s['evaluated']} sets ({kinds.get('study', 0)} study controller, {kinds.get('predictive', 0)} predictive), "
        f"{s['held_through_band_a']} held through 4-25 rad/s, readings {', '.join(s.get('readings') or [])}"
    )
    print()
    print(
        "| reading | sets | held 4-25 | together | best set | fitted | "
        + " | ".join(f"({k})" for k in CLAIMS)
        + " | total | best peak [rad/s] | exclusive, both >= 0.75 | exclusive, both >= 0.25 | held peaks in 17-23 |"
    )
    print("| --- |" + " --- |" * (11 + len(CLAIMS)))
    for name, r in (s.get("by_reading") or {}).items():
        b = r.get("best") or {}
        sc = b.get("scores") or {}
        peak = b.get("peak_omega")
        print(
            f"| {name} | {r['evaluated']} | {r['held_through_band_a']} | {r['best_together']} | {b.get('id', '-')} | "
            f"{b.get('n_fitted', '-')} | "
            + " | ".join(_score(sc.get(k)) for k in CLAIMS)
            + f" | {float(b.get('total', 0.0)):.2f} | {'-' if peak is None else f'{peak:g}'} | "
            f"{_pairs(r['exclusive_pairs'])} | {_pairs(r['exclusive_pairs_partly'])} | {r['held_peak_in_band']} |"
        )
    named = s.get("predicted") or []
    if named:
        print()
        print(
            "| set | reading | fitted | "
            + " | ".join(f"({k})" for k in CLAIMS)
            + " | total | claims kept ±10 % | pen kept 15 s | delay margin [ms] |"
        )
        print("| --- |" + " --- |" * (6 + len(CLAIMS)))
        for r in sorted(named, key=lambda r: r["id"]):
            rb = r.get("robust") or {}
            sc = r.get("scores") or {}
            dm = rb.get("delay_margin_ms")
            print(
                f"| {r['id']} | {r.get('reading', 'literal')} | {r.get('n_fitted')} | "
                + " | ".join(_score(sc.get(k)) for k in CLAIMS)
                + f" | {float(r.get('total') or 0.0):.2f} | {rb.get('perturbation_kept', 0.0):.0%} | "
                f"{rb.get('long_run_kept', 0.0):.0%} | {'lost' if dm is None else f'{dm:g}'} |"
            )
    results = Path(ap.parse_args(argv).summary).with_name("results.jsonl.gz")
    if results.exists():
        rows = servo_rows(results)
        servo_table(rows)
        servo_map(rows)
    return 0


def servo_rows(path: Path) -> list[dict]:
    """The scored sets of the collocated and servo readings in a ``results.jsonl.gz``, read once (a line that
    names neither reading is not decoded: two thirds of the readings search)."""
    import gzip

    rows = []
    with gzip.open(path, "rt") as fh:
        for line in fh:
            if '"collocated"' not in line and '"servo"' not in line:
                continue
            r = json.loads(line)
            if r.get("reading") in ("collocated", "servo") and "scores" in r:
                rows.append(r)
    return rows


def servo_table(rows: list[dict]) -> None:
    """The collocated reading's sets as wrist servos: bandwidth ω_w = sqrt(K_T / J) and damping ratio
    ζ = D_T / (2 J ω_w) on each set's own J (scripts/wrist_servo_map.py), in bands of ω_w."""
    from pen_common.core.params import load_config
    from pen_controller_node.core.controller import GAIN_SCALE
    from pen_lab.core.experiments.front_space import Candidate
    from pen_lab.core.experiments.wrist_servo import SERVO_INERTIA_KEYS, servo_inertia

    base = load_config()
    edges = (0.0, 10.0, 20.0, 25.0, 31.0, math.inf)
    bands: dict = {}
    inertia_of: dict = {}  # J per set of the overrides it reads: a whole configuration per set took 2-3 ms
    for r in rows:
        if r.get("reading") != "collocated":
            continue
        over = Candidate.from_dict(r).overrides()
        m = base.controller.manipulation
        scale = GAIN_SCALE[
            over.get("pen_controller.manipulation.gain_units", m.gain_units)
        ]  # as the controller reads them
        k_t = float(over.get("pen_controller.manipulation.stiffness", m.stiffness)) * scale
        d_t = float(over.get("pen_controller.manipulation.damping", m.damping)) * scale
        key = tuple(sorted((k, v) for k, v in over.items() if k.endswith(SERVO_INERTIA_KEYS)))
        if [k for k, _ in key] == ["base.inertia"]:  # the readings search fits I_b alone of these
            j = servo_inertia(base, base_inertia=float(key[0][1]))
        else:
            if key not in inertia_of:
                inertia_of[key] = servo_inertia(base.with_overrides(dict(key)))
            j = inertia_of[key]
        w = math.sqrt(k_t / j)
        z = d_t / (2.0 * j * w)
        i = next(k for k in range(len(edges) - 1) if edges[k] <= w < edges[k + 1])
        b = bands.setdefault(i, {"n": 0, "held": 0, "z": [], "hits": {k: 0 for k in CLAIMS}})
        b["n"] += 1
        b["held"] += r.get("rejected_at") is None
        b["z"].append(z)
        for k in CLAIMS:
            b["hits"][k] += (r["scores"].get(k) or 0.0) >= 0.75
    if not bands:
        return
    print()
    print("| ω_w [rad/s] | sets | held 4-25 | ζ median | ζ max | " + " | ".join(f"({k}) sets" for k in CLAIMS) + " |")
    print("| --- |" + " --- |" * (4 + len(CLAIMS)))
    for i in sorted(bands):
        b = bands[i]
        zs = sorted(b["z"])
        hi = "" if math.isinf(edges[i + 1]) else f"{edges[i + 1]:g}"
        print(
            f"| {edges[i]:g}-{hi} | {b['n']} | {b['held']} | {zs[len(zs) // 2]:.2g} | {zs[-1]:.2g} | "
            + " | ".join(str(b["hits"][k]) for k in CLAIMS)
            + " |"
        )


def servo_map(rows: list[dict]) -> None:
    """The servo reading's sets (drawn in ω_w, ζ: ``--readings servo``) on a map of (ω_w, ζ): per cell,
    the sets with (c) and (d) both >= 0.75 / those held through 4-25 rad/s / all; then the sets with the
    most claims reproduced (>= 0.75) together.  Prints nothing for a search without servo sets."""
    rows = [r for r in rows if r.get("reading") == "servo"]
    if not rows:
        return
    w_edges = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 45.0, 60.0)
    z_edges = (0.05, 0.1, 0.2, 0.3, 0.45, 0.7, 1.0, 1.5)

    def cell(v: float, edges) -> int:
        return min(max(next((k for k in range(len(edges) - 1) if v < edges[k + 1]), len(edges) - 2), 0), len(edges) - 2)

    grid: dict = {}
    for r in rows:
        v = r["values"]
        key = (cell(v["servo_bandwidth"], w_edges), cell(v["servo_damping_ratio"], z_edges))
        g = grid.setdefault(key, [0, 0, 0])
        sc = r["scores"]
        g[0] += (sc.get("c") or 0.0) >= 0.75 and (sc.get("d") or 0.0) >= 0.75
        g[1] += r.get("rejected_at") is None
        g[2] += 1
    print()
    print(f"servo reading, {len(rows)} sets: (c) and (d) both >= 0.75 / held 4-25 rad/s / sets, by ω_w and ζ")
    print()
    print(
        "| ω_w [rad/s] \\ ζ | "
        + " | ".join(f"{z_edges[j]:g}-{z_edges[j + 1]:g}" for j in range(len(z_edges) - 1))
        + " |"
    )
    print("| --- |" + " --- |" * (len(z_edges) - 1))
    for i in range(len(w_edges) - 1):
        cells = ["/".join(str(x) for x in grid.get((i, j), (0, 0, 0))) for j in range(len(z_edges) - 1)]
        print(f"| {w_edges[i]:g}-{w_edges[i + 1]:g} | " + " | ".join(cells) + " |")

    def together(r) -> int:
        return sum((r["scores"].get(k) or 0.0) >= 0.75 for k in CLAIMS)

    most = max(together(r) for r in rows)
    best = sorted((r for r in rows if together(r) >= max(most - 1, 1)), key=lambda r: (-together(r), -r["total"]))
    print()
    print(f"most claims together: {most}; the sets with {max(most - 1, 1)} or more (up to 12)")
    print()
    print("| set | together | ω_w [rad/s] | ζ | fitted | " + " | ".join(f"({k})" for k in CLAIMS) + " | total |")
    print("| --- |" + " --- |" * (5 + len(CLAIMS)))
    for r in best[:12]:
        v = r["values"]
        print(
            f"| {r['id']} | {together(r)} | {v['servo_bandwidth']:.1f} | {v['servo_damping_ratio']:.2f} | "
            f"{r['n_fitted']} | " + " | ".join(_score(r["scores"].get(k)) for k in CLAIMS) + f" | {r['total']:.2f} |"
        )


if __name__ == "__main__":
    raise SystemExit(main())
