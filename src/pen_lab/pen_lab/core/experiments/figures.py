"""The experiments' figures, by name (matplotlib, Agg backend; PNG, plus SVG and/or PDF on request).

Each function takes already computed data and a path; none runs a simulation.
Figure numbers are the study's.  Every figure is written by :func:`save_figure`
(the PNG always, since report.md embeds it; ``formats`` adds SVG and PDF beside
it), keeps its legend outside the axes (:func:`legend_outside`) so that it never
covers data, and draws lost points in a strip of their own below the axes
(:func:`add_lost_strip`) instead of on the curves.

The pieces: how a figure is written in :mod:`.figure_files`, the sweep's figures
in :mod:`.figures_sweep`, single runs' in :mod:`.figures_run`; this module
names them all (``from pen_lab.core.experiments.figures import ...``).
"""

from __future__ import annotations

from pen_lab.core.experiments.figure_files import (
    FIGURE_FORMATS,
    PNG_DPI,
    _plt,
    add_lost_strip,
    ensure_dir,
    figure_paths,
    legend_outside,
    parse_formats,
    save_figure,
)
from pen_lab.core.experiments.figures_run import plot_controller_action, plot_estimator_accel, plot_estimator_position
from pen_lab.core.experiments.figures_sweep import (
    plot_bifurcation,
    plot_frequency_response,
    plot_phase_portraits,
    plot_q_theta,
    plot_resonance,
)

__all__ = [
    "FIGURE_FORMATS",
    "PNG_DPI",
    "_plt",
    "parse_formats",
    "figure_paths",
    "save_figure",
    "legend_outside",
    "add_lost_strip",
    "plot_frequency_response",
    "plot_bifurcation",
    "plot_phase_portraits",
    "plot_q_theta",
    "plot_resonance",
    "plot_controller_action",
    "plot_estimator_accel",
    "plot_estimator_position",
    "ensure_dir",
]
