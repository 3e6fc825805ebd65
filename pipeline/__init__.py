"""The headless core of MuscleBench: imaging, outlining, reconstruction,
slicing, the muscle model and the file formats. Imports no Qt."""
