"""Plots (matplotlib, imported lazily; figures are drawn with the Agg canvas, no display needed)."""
