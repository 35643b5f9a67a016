"""pen_lab: the lab beside the product (experiments, calibration, the report and its figures, the linear model, the exercises, the executor); see docs/architecture.md."""
