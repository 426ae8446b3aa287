"""Plotting: the only place that imports matplotlib.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot
state), so they work in scripts, notebooks and headless CI alike.
"""
