"""Measurements made by code that shares nothing with tmpopt's fits.

The force law is transcribed from the thesis's Appendix A (MATLAB, degrees, branches)
rather than imported from :mod:`tmpopt.model.forcelaw`; jumps are integrated by SciPy's
LSODA or Radau (tmpopt's simulator uses DOP853 and its fits Runge-Kutta shooting or
collocation); the files are laid out as a bench writes them (a camera clock, frames at
rest before the release, marker offsets, dropped frames, an untared load cell).
"""
