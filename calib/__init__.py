"""calib: the hybrid analytical-computational calibrator (Qu et al. 2019, Section 4) and the CLI."""
