"""Analysis of runs: samples -> trajectory, metrics, figures, report, variant tables."""
