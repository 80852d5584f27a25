"""tmpopt.design"""
