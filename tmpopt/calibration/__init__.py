"""tmpopt.calibration"""
