"""pen_common core"""
