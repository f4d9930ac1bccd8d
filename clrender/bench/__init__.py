"""Measurement: `clrender bench` and its sections (accuracy, perf, effects), the ground-truth
references the accuracy section compares against, and the error metrics."""
