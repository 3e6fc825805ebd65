"""Slicing a muscle surface with planes perpendicular to its line of action
into a ``.points`` library."""
