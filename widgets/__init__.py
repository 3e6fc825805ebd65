"""Reusable Qt widgets; they show state, emit intent signals and call
``pipeline``, never ``app``."""
