"""pen_estimator_node core"""
