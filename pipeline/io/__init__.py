"""Files MuscleBench reads and writes: the study folder, slice images, outlines,
``.points`` libraries, meshes and time series, all written atomically."""
