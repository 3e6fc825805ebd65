"""The built-in trajectory types, one module each; :mod:`pipeline.model.trajectory`
registers them."""
