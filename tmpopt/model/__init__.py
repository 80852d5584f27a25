"""tmpopt.model"""
