"""`pen-hand calibrate`: search the study's open parameters for its section 6 results.

Two searches share the command.  The multi-objective one (stages
``front``, ``robust``, ``--export``) scores every claim separately, counts the
fitted parameters, and keeps the Pareto front (:mod:`pen_lab.core.experiments.front`);
the single-score one of the first calibration (stages ``random``, ``refine``,
``validate``) sums the claims (:mod:`pen_lab.core.experiments.calibrate`).
"""

from __future__ import annotations

from pen_hand.cli import add_config_arguments
from pen_lab.cli import add_backend_arguments, add_format_arguments, backend_of

__all__ = ["ORDER", "EXAMPLE", "register", "main"]

#: place in ``pen-hand --help`` (smaller first; pen_hand.cli): after report
ORDER = 70

EXAMPLE = """\
pen-hand calibrate --out runs/front --stage front --n 5200 --seed 13 --jobs 2
pen-hand calibrate --out runs/front --stage front-refine --n 800 --seed 14 --top 20 --jobs 2
pen-hand calibrate --out runs/front --stage robust --top 40 --jobs 2
pen-hand calibrate --out runs/front --stage front-admissible --jobs 2
pen-hand calibrate --out runs/front --stage robust --admissible --top 20 --jobs 2
pen-hand calibrate --out runs/front --stage front-check --admissible --top 8 --jobs 2
pen-hand calibrate --out runs/front --export docs/report/front
pen-hand calibrate --out runs/front --stage front --n 100000 --seed 13 --scheduler tcp://HOST:8786
pen-hand calibrate --out runs/front-readings --stage front --n 6800 --seed 21 --jobs 2 --kinds study
pen-hand calibrate --out runs/front-readings --stage robust --per-reading --top 1 --jobs 2
pen-hand calibrate --out runs/front-readings --export docs/report/front_readings
pen-hand calibrate --out runs/calib --stage random --n 400 --seed 1 --jobs 1
pen-hand calibrate --out runs/calib --stage refine --n 300 --seed 2 --top 8 --width 0.2
pen-hand calibrate --out runs/calib --stage validate --top 40 --jobs 1
pen-hand calibrate --out runs/calib --export docs/report/calibration"""


def register(subparsers) -> None:
    """Add the ``calibrate`` subcommand to ``subparsers``."""
    from pen_lab.core.experiments import defaults as D

    p = subparsers.add_parser(
        "calibrate",
        help="search the open parameters, gains and wrist inertia for the study's claims (a)-(f): a Pareto front",
        description=f"Evaluate candidate parameter sets (closed loop in-process, A = {D.AMPLITUDE:g} rad, "
        f"{D.DURATION:g} s at each scoring frequency) and score each of the study's section 6 claims. "
        "Stage front (the multi-objective search): every claim its own objective plus the number of fitted "
        "parameters, both controllers, candidate i of --seed always the same set (a larger --n extends a search); "
        "a set is rejected at its first lost pen in 4-25 rad/s.  Stage robust: the front's --top best sets "
        "evaluated in full, under ±10 % changes of each parameter, over 15 s runs and for their delay margin. "
        "Stage front-check: the robust front's --top best sets by the rule read as `pen-hand report` reads them "
        "(full grid, period classes from the longer bifurcation runs); the rule over those readings picks the "
        "default.  --export writes the front, the claim pairs, the predicted/fitted table and a figure.  "
        "Results are appended to OUT/*.jsonl as they complete; a rerun skips what is done.  "
        "Stages random/refine/validate: the single-score search of the first calibration "
        "(best set in OUT/best.json and OUT/best_overrides.txt, usable as --set arguments).",
        epilog="example: " + " | ".join(EXAMPLE.splitlines()),
    )
    add_config_arguments(p)
    p.add_argument("--out", default="runs/calibration", help="results folder (default runs/calibration)")
    p.add_argument(
        "--stage",
        choices=("front", "front-refine", "front-admissible", "robust", "front-check", "random", "refine", "validate"),
        default="front",
        help="front: the multi-objective random search (default); front-refine: children of the front's --top "
        "best sets and of the configured set (a local search; fitted parameters can return to nominal); "
        "front-admissible: screen every set that held the pen through 4-25 rad/s for what a default must "
        "keep (section 4.3 drop at rest, centred, one sample of delay, estimator); "
        "robust: robustness of the front's --top sets (--admissible: of the admissible sets' front); front-check: the strict check of the robust front's "
        "--top best (default 6), the last step of the rule that picks the default; "
        "random: sample the box; refine: perturb the best sets so far; "
        f"validate: rerun the --top best on the full {D.OMEGA_MIN:g}..{D.OMEGA_MAX:g} rad/s grid "
        "and pick the best",
    )
    p.add_argument("--n", type=int, default=50, help="candidates in this stage (default 50)")
    p.add_argument(
        "--admissible",
        action="store_true",
        help="robust, front-check: only the sets stage front-admissible found admissible",
    )
    p.add_argument(
        "--kinds",
        default="study,predictive",
        help="front: the controllers whose candidates run, comma-separated (default study,predictive); the "
        "others are drawn but skipped (candidate i stays the same set; a rerun with both fills them in)",
    )
    p.add_argument(
        "--per-reading",
        action="store_true",
        help="robust: the --top best of each reading's own front (the study controller's), not of the whole front",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the stage (default 0)")
    p.add_argument(
        "--readings",
        default=",".join(D.SEARCH_READINGS),
        help="front: the readings of eq 5.10 the study controller's sets are drawn from, comma-separated "
        f"(default {','.join(D.SEARCH_READINGS)}; allowed: {', '.join(D.READING_NAMES)}; literal alone draws the sets "
        "of the search in docs/report/front)",
    )
    p.add_argument(
        "--top",
        type=int,
        default=None,
        help="robust: how many of the front's best sets to measure (default 30); front-check: how many "
        "of the robust front's best to read strictly (default 6); "
        "refine: how many best sets to perturb (default 5); validate: how many to rerun (default 5)",
    )
    p.add_argument(
        "--width",
        type=float,
        default=None,
        help="refine, front-refine: perturbation width, decades (log dims) or fraction of the box "
        "(default 0.25 for refine, 0.15 for front-refine)",
    )
    p.add_argument(
        "--from-admissible",
        action="store_true",
        help="refine: perturb the admissible sets of the validation stage instead of the best scores",
    )
    add_backend_arguments(p, jobs_default=1, jobs_help="worker processes (default 1: the CPU is shared)")
    add_format_arguments(p)
    p.add_argument("--show", action="store_true", help="only print the best results so far")
    p.add_argument(
        "--export",
        metavar="DIR",
        help="only export OUT's results to DIR: a front folder (stages front, front-refine, robust, front-check) "
        "as DIR/front_summary.json, front.csv, results.jsonl.gz and front.png (e.g. docs/report/front); "
        "a single-score folder (random, refine, validate) as DIR/summary.json and top.csv (e.g. docs/report/calibration)",
    )
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=main)


def main(args) -> int:
    """Run one calibration stage of ``args`` (or --show, --export) and print the best set."""
    from pathlib import Path

    from pen_common.core.params import load_config
    from pen_lab.core.experiments.calibrate import rank, run_search
    from pen_lab.core.experiments.calibration_summary import describe
    from pen_lab.core.experiments.front import read_jsonl

    backend = backend_of(args)  # refuses a bad --jobs/--scheduler/--workers before anything runs
    if args.export or args.show:
        # what the folder holds decides, not --stage (its default is front): a random search's --export, an
        # example of --help, read it as a front and ended in a KeyError
        held = _folder_kind(Path(args.out))
        option = "--export" if args.export else "--show"
        if args.export and Path(args.export).exists() and not Path(args.export).is_dir():
            raise ValueError(f"--export {args.export!r}: exists and is not a folder; allowed: a folder (made if new)")
        if held is None:
            raise ValueError(f"--out {args.out!r}: holds no search (no search.json or results.jsonl) for {option}")
        if args.show and held == "front":
            raise ValueError(
                f"--show {args.out!r}: a multi-objective (front) search, which has no single ranking; "
                "allowed: --export DIR (its front, pairs and chosen set)"
            )
    else:
        held = None
    is_front = held == "front" if held is not None else _is_front(Path(args.out)) or args.stage in FRONT_STAGES
    if args.export and is_front:
        from pen_lab.core.experiments.front_summary import export_front

        s = export_front(args.out, args.export, formats=getattr(args, "formats", ("png",)))
        ch = s.get("chosen") or {}
        print(
            f"{s['evaluated']} sets, front of {s['front_size']}; chosen {ch.get('id', '-')} "
            f"({ch.get('reproduced', '?')} claims reproduced); wrote {args.export}/"
        )
        return 0
    if is_front and not args.show:
        return _front_stage(args, backend)
    if args.export:
        from pen_lab.core.experiments.calibration_summary import export_summary

        s = export_summary(args.out, args.export)
        print(f"best {s['best_id']}: score {s['best_total']:.2f} / 6; wrote {args.export}/summary.json, top.csv")
        return 0
    if args.show:
        ranked = rank(read_jsonl(Path(args.out) / "results.jsonl"))
        if not ranked:
            raise ValueError(f"no results in {args.out}/results.jsonl")
        for r in ranked[:3]:
            print(describe(r))
        print(f"{len(ranked)} candidates evaluated")
        return 0
    cfg = load_config(args.config, args.set)
    if args.stage == "validate":
        from pen_lab.core.experiments.calibrate import validate_top

        val = validate_top(cfg, args.out, top=args.top or 5, jobs=backend)
        for r in val:
            from pen_lab.core.experiments.admissibility import centred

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
        jobs=backend,
        top=args.top or 5,
        width=0.25 if args.width is None else args.width,
        progress=not args.no_progress,
        from_admissible=args.from_admissible,
    )
    print(describe(ranked[0]))
    print(f"{len(ranked)} candidates evaluated; best set in {args.out}/best.json")
    return 0


#: the stages of the multi-objective search
FRONT_STAGES = ("front", "front-refine", "front-admissible", "robust", "front-check")


def _folder_kind(out) -> str | None:
    """``front`` or ``single`` for a folder holding a search (its search.json, or a results.jsonl alone: an older
    single-score one), None for one holding none."""
    if _is_front(out):
        return "front"
    return "single" if (out / "search.json").is_file() or (out / "results.jsonl").is_file() else None


def _is_front(out) -> bool:
    """Whether ``out`` holds a multi-objective search (its search.json says so)."""
    import json

    meta = out / "search.json"
    try:
        return json.loads(meta.read_text()).get("kind") == "front"
    except (OSError, ValueError):
        return False


def _front_stage(args, backend) -> int:
    """Stage ``front`` (the search) or ``robust`` of the multi-objective calibration; prints the front's head."""
    from pen_common.core.params import load_config
    from pen_lab.core.experiments import front as F
    from pen_lab.core.experiments import front_check as FC
    from pen_lab.core.experiments.front_summary import describe_set

    cfg = load_config(args.config, args.set)
    only = None
    if args.admissible:
        only = FC.admissible_ids(args.out)
        if only is None:
            raise ValueError(f"--admissible: no '{args.out}/admissible.jsonl'; run --stage front-admissible first")
    if args.stage == "front-admissible":
        rows = FC.run_screen(cfg, args.out, jobs=backend, progress=not args.no_progress)
        ok = sum(bool(r.get("admissible")) for r in rows)
        failed: dict = {}
        for r in rows:
            if not r.get("admissible"):
                failed[r.get("failed")] = failed.get(r.get("failed"), 0) + 1
        print(
            f"{len(rows)} sets screened: {ok} admissible; failed first at "
            + ", ".join(f"{k} {n}" for k, n in sorted(failed.items(), key=lambda kv: -kv[1]))
            + f"; {args.out}/admissible.jsonl"
        )
        return 0
    if args.stage == "robust":
        rob = F.run_robust(
            cfg,
            args.out,
            top=args.top or 30,
            jobs=backend,
            progress=not args.no_progress,
            only=only,
            per_reading=args.per_reading,
        )
        chosen = F.choose_default(rob)
        if chosen is not None:
            print("chosen from the robust front:")
            print(describe_set(chosen))
        print(f"{len(rob)} sets measured; {args.out}/robust.jsonl")
        return 0
    if args.stage == "front-check":
        from pathlib import Path

        marks = {"reproduced": "✔", "partly": "~", "not": "✘", "not tested": "?"}

        checked = FC.run_check(
            cfg, args.out, top=args.top or FC.CHECK_TOP, jobs=backend, progress=not args.no_progress, only=only
        )
        robust = F.read_jsonl(Path(args.out) / "robust.jsonl")
        for c in checked:
            st = c["strict"]
            verdict = " ".join(f"({k}){marks[st['verdicts'][k]]}" for k in F.CLAIM_KEYS)
            print(f"{c['id']:>16}  strict total {st['total']:.2f} / 6  {verdict}")
        every = F.read_jsonl(Path(args.out) / "check.jsonl")  # this call's and earlier ones'
        chosen = FC.choose_checked(robust, every)
        best = FC.choose_checked(robust, every, kind=None)
        if chosen is not None:
            print(
                f"chosen by the rule after the strict check ({FC.DEFAULT_KIND} controller, admissible): "
                f"{chosen['id']} ({chosen['strict']['total']:.2f} / 6)"
            )
        else:
            print("no checked set is admissible: no default chosen")
        if best is not None and (chosen is None or best["id"] != chosen["id"]):
            print(
                f"best admissible set of any controller: {best['id']} ({best['kind']}, {best['strict']['total']:.2f} / 6)"
            )
        print(f"{len(checked)} sets checked; {args.out}/check.jsonl")
        return 0
    if args.stage not in ("front", "front-refine"):
        raise ValueError(
            f"--stage {args.stage}: '{args.out}' holds a multi-objective search; "
            "use front, front-refine, robust or front-check"
        )
    results = F.run_front_search(
        cfg,
        args.out,
        n=args.n,
        seed=args.seed,
        refine=args.stage == "front-refine",
        top=args.top or 20,
        width=0.15 if args.width is None else args.width,
        jobs=backend,
        progress=not args.no_progress,
        readings=[r.strip() for r in args.readings.split(",") if r.strip()],
        kinds=[k.strip() for k in args.kinds.split(",") if k.strip()],
    )
    front = F.pareto_front(results)
    for r in front[:3]:
        print(describe_set(r))
    print(f"{len(results)} sets evaluated; front of {len(front)}; {args.out}/results.jsonl")
    return 0
