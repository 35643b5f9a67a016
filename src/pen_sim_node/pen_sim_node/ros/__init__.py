"""pen_sim_node ros"""
