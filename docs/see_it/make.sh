#!/usr/bin/env bash
# The two animations the README's "See it" section embeds (issue 14): run from the repository root.
#   bash docs/see_it/make.sh        (about 30 s; a few hundred kB each)
set -euo pipefail
run=$(mktemp -d)/see-it-run
.venv/bin/pen-hand run --in-process --duration 2 --out "$run"
.venv/bin/pen-hand animate "$run" --out docs/see_it/oscillation.gif --speed 0.5 --fps 15 --start 1 --end 2
.venv/bin/pen-hand drop --duration 0.4 --animate docs/see_it/drop.gif --speed 0.2 --fps 12
ls -l docs/see_it/*.gif
