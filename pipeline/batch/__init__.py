"""A whole study's muscles through reconstruction, slicing and evaluation, in parallel on Dask."""
