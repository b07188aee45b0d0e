"""Figures and animation of results."""
