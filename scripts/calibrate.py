#!/usr/bin/env python3
"""Standalone calibration search (same as `pen-hand calibrate`); see
pen_hand/experiments/calibrate.py.  Example (the committed search, docs/model.md
"Experiments and calibration"):

    python scripts/calibrate.py --out runs/calibration --stage random --n 400 --seed 1 --jobs 1
    python scripts/calibrate.py --out runs/calibration --stage refine --n 200 --seed 2 --jobs 2
"""
import sys

from pen_hand.cli import main

if __name__ == "__main__":
    sys.exit(main(["calibrate", *sys.argv[1:]]))
