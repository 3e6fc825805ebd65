"""Reconstruction: a muscle's outlines to its binary volume, surface, smoothed
and decimated meshes."""
