"""pen_controller_node core"""
