"""pen_common ros"""
