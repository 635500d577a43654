"""Analyses of a layout along a motion: tensionability, geometry, stability, layout design
(design, default frames), the workspace map."""
