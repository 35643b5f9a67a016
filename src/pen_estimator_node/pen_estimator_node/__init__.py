"""pen_estimator_node: see docs/architecture.md."""
