"""Step 1 to 3 of the slice editor: colour thresholds, the rough outline from a
seed click, refinement, propagation and interpolation along the stack."""
