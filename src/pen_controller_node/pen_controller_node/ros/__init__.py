"""pen_controller_node ros"""
