"""pen_estimator_node ros"""
