"""The dynamic muscle model: wireframe, poses with constant volume, measures,
trajectories."""
