"""tmpopt.report"""
