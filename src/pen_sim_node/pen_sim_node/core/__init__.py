"""pen_sim_node core"""
