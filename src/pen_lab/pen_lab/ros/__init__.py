"""pen_lab ros"""
