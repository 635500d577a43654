"""Analyses of a layout along a motion: tensionability, geometry, stability, layout search."""
