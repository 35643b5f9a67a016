"""pen_hand core"""
