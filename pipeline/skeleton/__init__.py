"""Skeleton-driven poses: an OpenSim model's joints move a ``.points``
library along its muscle paths.

- :mod:`~pipeline.skeleton.model`: load an ``.osim`` model through
  ``opensim``; coordinates, muscles, wrap objects, bone meshes; pose it.
- :mod:`~pipeline.skeleton.wrap`: wrap objects and how deep a surface cuts into them.
- :mod:`~pipeline.skeleton.attach`: the muscle map and the registration of
  the library's space onto the model's at a reference pose.
- :mod:`~pipeline.skeleton.posing`: pose the attached muscles along the
  model's paths, frame by frame.
"""
