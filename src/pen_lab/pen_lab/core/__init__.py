"""pen_lab core"""
