"""tmpopt.runtime"""
