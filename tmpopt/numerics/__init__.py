"""tmpopt.numerics"""
