"""Plots. matplotlib is imported lazily inside the plotting functions, never at package import."""
