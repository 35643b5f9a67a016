"""The study's experiments (section 6): sweeps, portraits, period detection, resonance, calibration, report.

Import the modules by name (``from pen_lab.core.experiments.sweep import run_sweep``);
the settings they share are in :mod:`.defaults`.
"""

__all__: list[str] = []
