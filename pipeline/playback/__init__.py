"""Playing trajectories through the model frame by frame, and exporting the
frames."""
