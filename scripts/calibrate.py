#!/usr/bin/env python3
"""Standalone calibration search (same as `pen-hand calibrate`); see
pen_lab/core/experiments/calibrate.py.  Example (the committed search, docs/model.md
"Experiments and calibration"):

    python scripts/calibrate.py --out runs/calib --stage random --n 400 --seed 1 --jobs 1
    python scripts/calibrate.py --out runs/calib --stage refine --n 300 --seed 2 --top 8 --width 0.2 --jobs 1
    python scripts/calibrate.py --out runs/calib --stage refine --n 300 --seed 3 --top 6 --width 0.1 --jobs 1
    python scripts/calibrate.py --out runs/calib --stage refine --n 300 --seed 4 --top 6 --width 0.08 --jobs 1
    python scripts/calibrate.py --out runs/calib --stage validate --top 40 --jobs 1
    python scripts/calibrate.py --out runs/calib --stage refine --n 300 --seed 5 --top 3 --width 0.06 --from-admissible --jobs 1
    python scripts/calibrate.py --out runs/calib --stage validate --top 60 --jobs 1
    python scripts/calibrate.py --out runs/calib --export docs/report/calibration
"""

import sys

from pen_hand.cli import main

if __name__ == "__main__":
    sys.exit(main(["calibrate", *sys.argv[1:]]))
