"""The experiments' defaults, by name: the one place each study figure's setting is written.

Every experiment, command-line default and script that reproduces a figure of
the study uses these names instead of restating the number.  Where an
experiment runs "the default oscillation" (whatever the configuration says),
it reads ``pen_controller.reference.amplitude``/``frequency`` and
``pen_hand.duration`` from the configuration (config/pen_hand.yaml) instead;
those happen to hold the same values today.

The drop exercise's geometry belongs to the plant package
(:mod:`pen_lab.core.drop`, which cannot import this one); it is defined
there once and re-exported here.
"""

from __future__ import annotations

from pen_lab.core.drop import DROP_DURATION, DROP_GAP, DROP_OFFSET

__all__ = [
    "AMPLITUDE",
    "DURATION",
    "FIG_5_1_OMEGA",
    "FIG_5_1_DURATION",
    "OMEGA_MIN",
    "OMEGA_MAX",
    "OMEGA_STEP",
    "RECORD_RATE_HZ",
    "PORTRAIT_RECORD_RATE_HZ",
    "BIFURCATION_SETTLE",
    "BIFURCATION_PERIODS",
    "DROP_GAP",
    "DROP_OFFSET",
    "DROP_DURATION",
    "DROP_FIGURE_DURATION",
    "DROP_FIGURE_RECORD_RATE_HZ",
    "DELAY_DURATION",
    "DELAY_OMEGAS",
    "LOW_OMEGAS",
    "JITTER_MS",
    "ROBUST_PERTURBATION",
    "ROBUST_DURATION",
    "ROBUST_DELAY_OMEGA",
    "ROBUST_DELAY_DURATION",
    "ROBUST_DELAY_MAX_MS",
]

#: A of the reference q_r = A sin(ω t) [rad] (study section 5.4; Figures 5.1, 6.3-6.6)
AMPLITUDE = 0.7
#: simulated time of one run of the frequency response and the portraits [s]
#: (study section 6.2, Figure 6.3: "5 seconds")
DURATION = 5.0
#: the operating point of Figure 5.1 and the resonance quoted in sections 5.4/6.2 [rad/s]
FIG_5_1_OMEGA = 19.0
#: simulated time drawn in the report's Figure 5.1 [s] (study Figure 5.1's time axis)
FIG_5_1_DURATION = 2.0
#: the forcing-frequency grid of Figure 6.3 [rad/s]: 1..60 in steps of 1 (study section 6.2)
OMEGA_MIN = 1.0
OMEGA_MAX = 60.0
OMEGA_STEP = 1.0
#: rate of the high-rate plant record of a sweep point [Hz] (ours: Poincaré sections, squareness)
RECORD_RATE_HZ = 1000.0
#: rate of the high-rate plant record of the phase portraits [Hz] (ours: smooth Figures 6.4-6.6)
PORTRAIT_RECORD_RATE_HZ = 5000.0
#: the bifurcation sweep: transient [s], then forcing periods 2π/ω sampled (ours, beside
#: study section 6.3's period doubling)
BIFURCATION_SETTLE = 3.0
BIFURCATION_PERIODS = 30
#: DROP_GAP [m], DROP_OFFSET [m], DROP_DURATION [s]: the section 4.3 exercise
#: (:mod:`pen_lab.core.drop`, docs/model.md "A-drop-gap")
#: simulated time of the drop in Figures 4.3-4.4 (and the estimator checks on it) [s]
DROP_FIGURE_DURATION = 0.5
#: rate of the high-rate plant record of Figures 4.3-4.4 [Hz] (ours)
DROP_FIGURE_RECORD_RATE_HZ = 10000.0
#: simulated seconds of one delay trial [s] (ours, issue 9: long enough that a slowly growing
#: oscillation shows; the 5 s of Figure 6.3 keeps pens that 20 s loses)
DELAY_DURATION = 20.0
#: forcing frequencies of the delay-margin comparison [rad/s] (study Figs 6.3-6.5's 4..58 rad/s)
DELAY_OMEGAS = (4.0, 12.0, 19.0, 25.0, 46.0, 58.0)
#: the grid's frequencies below claim (a)'s band [rad/s]: the scoring runs start at 4 rad/s, but Figure 6.3 starts
#: at 1 with the pen held and tracking; a default must keep the pen there too (admissibility, issue 20)
LOW_OMEGAS = (1.0, 2.0, 3.0)
#: jitter on top of a delay: 0..this uniformly on each channel [ms] (ours, issue 9; [A-jitter])
JITTER_MS = 30.0
#: relative change of each parameter in the robustness check (issue 13: ±10 %)
ROBUST_PERTURBATION = 0.10
#: simulated time of the long runs of the robustness check [s] (issue 13: "15 s runs")
ROBUST_DURATION = 15.0
#: forcing frequency of the delay margin of the robustness check [rad/s]: Figure 5.1's operating point
ROBUST_DELAY_OMEGA = FIG_5_1_OMEGA
#: simulated time of each delay trial of the robustness check [s] (shorter than the
#: 20 s of :data:`DELAY_DURATION`: a front of tens of sets is scanned)
ROBUST_DELAY_DURATION = 10.0
#: largest delay the robustness check scans [ms]
ROBUST_DELAY_MAX_MS = 250.0
#: the readings of eq 5.10 a front search can draw (:mod:`.front_readings`, which defines each), and those it
#: draws by default: the sampled ones (a continuous-rate set costs about 15x the CPU)
READING_NAMES = (
    "literal",
    "collocated",
    "blend",
    "literal-continuous",
    "collocated-continuous",
    "blend-continuous",
    "servo",
)
SEARCH_READINGS = ("literal", "collocated", "blend")
