"""pen_hand ros"""
