"""pen_controller_node: see docs/architecture.md."""
