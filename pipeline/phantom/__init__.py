"""The synthetic phantom study with its ground truth, and the evaluation of
outlines against that truth."""
