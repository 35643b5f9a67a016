"""`pen-hand calibrate`: search the study's open parameters for its section 6 results."""

from __future__ import annotations

__all__ = ["EXAMPLE", "register", "main"]

EXAMPLE = """\
pen-hand calibrate --out runs/calib --stage random --n 400 --seed 1 --jobs 1
pen-hand calibrate --out runs/calib --stage refine --n 300 --seed 2 --top 8 --width 0.2
pen-hand calibrate --out runs/calib --stage validate --top 40 --jobs 1
pen-hand calibrate --out runs/calib --export docs/report/calibration"""


def register(subparsers) -> None:
    """Add the ``calibrate`` subcommand to ``subparsers``."""
    from pen_hand.cli import add_config_arguments
    from pen_hand.core.experiments import defaults as D

    p = subparsers.add_parser(
        "calibrate",
        help="search μ_s, ε, K_s, η, γ, K_T, D_T for the study's claims (a)-(f)",
        description=f"Evaluate candidate parameter sets (closed loop in-process, A = {D.AMPLITUDE:g} rad, "
        f"{D.DURATION:g} s at each scoring frequency) and score how many of the study's section 6 claims each reproduces. "
        "Deterministic from --seed; results are appended to OUT/results.jsonl and a rerun skips "
        "candidates already evaluated.  The best set goes to OUT/best.json and "
        "OUT/best_overrides.txt (usable as --set arguments).",
        epilog="example: " + " | ".join(EXAMPLE.splitlines()),
    )
    add_config_arguments(p)
    p.add_argument("--out", default="runs/calibration", help="results folder (default runs/calibration)")
    p.add_argument(
        "--stage",
        choices=("random", "refine", "validate"),
        default="random",
        help="random: sample the box; refine: perturb the best sets so far; "
        f"validate: rerun the --top best on the full {D.OMEGA_MIN:g}..{D.OMEGA_MAX:g} rad/s grid "
        "and pick the best",
    )
    p.add_argument("--n", type=int, default=50, help="candidates in this stage (default 50)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the stage (default 0)")
    p.add_argument("--top", type=int, default=5, help="refine: how many best sets to perturb (default 5)")
    p.add_argument(
        "--width",
        type=float,
        default=0.25,
        help="refine: perturbation width, decades (log dims) or fraction of the box (default 0.25)",
    )
    p.add_argument(
        "--from-admissible",
        action="store_true",
        help="refine: perturb the admissible sets of the validation stage instead of the best scores",
    )
    p.add_argument("--jobs", "-j", type=int, default=1, help="worker processes (default 1: the CPU is shared)")
    p.add_argument("--show", action="store_true", help="only print the best results so far")
    p.add_argument(
        "--export",
        metavar="DIR",
        help="only write DIR/summary.json and DIR/top.csv from OUT (e.g. docs/report/calibration)",
    )
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=main)


def main(args) -> int:
    """Run one calibration stage of ``args`` (or --show, --export) and print the best set."""
    from pathlib import Path

    from pen_common.core.params import load_config
    from pen_hand.core.experiments.calibrate import rank, read_results, run_search
    from pen_hand.core.experiments.calibration_summary import describe

    if args.export:
        from pen_hand.core.experiments.calibration_summary import export_summary

        s = export_summary(args.out, args.export)
        print(f"best {s['best_id']}: score {s['best_total']:.2f} / 6; wrote {args.export}/summary.json, top.csv")
        return 0
    if args.show:
        ranked = rank(read_results(Path(args.out) / "results.jsonl"))
        if not ranked:
            raise ValueError(f"no results in {args.out}/results.jsonl")
        for r in ranked[:3]:
            print(describe(r))
        print(f"{len(ranked)} candidates evaluated")
        return 0
    cfg = load_config(args.config, args.set)
    if args.stage == "validate":
        from pen_hand.core.experiments.calibrate import validate_top

        val = validate_top(cfg, args.out, top=args.top, jobs=args.jobs)
        for r in val:
            from pen_hand.core.experiments.admissibility import centred

            why = [
                w
                for w, bad in (
                    ("pen not centred at 19 rad/s", not centred(r)),
                    ("section 4.3 drop not at rest", r.get("drop_rest_s") is None),
                    ("lost with 1 sample of command delay", not r.get("held_with_delay")),
                    ("eq 4.3 no longer follows q̈ in the drop", not r.get("estimator_follows")),
                )
                if bad
            ]
            print(
                f"  {r['id']}: full-grid score {r['total']:.2f} (scoring-grid {r.get('grid_total', float('nan')):.2f})"
                + (f"; inadmissible: {', '.join(why)}" if why else "")
            )
        print(describe(val[0]))
        print(f"best validated set in {args.out}/best.json")
        return 0
    ranked = run_search(
        cfg,
        args.out,
        stage=args.stage,
        n=args.n,
        seed=args.seed,
        jobs=args.jobs,
        top=args.top,
        width=args.width,
        progress=not args.no_progress,
        from_admissible=args.from_admissible,
    )
    print(describe(ranked[0]))
    print(f"{len(ranked)} candidates evaluated; best set in {args.out}/best.json")
    return 0
