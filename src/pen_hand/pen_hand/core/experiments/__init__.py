"""The study's experiments (section 6): sweeps, portraits, period detection, resonance, calibration, report."""
