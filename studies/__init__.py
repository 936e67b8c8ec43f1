"""What users run: sweeps, validation, sensitivity analyses, datasets, the ``wrist-bioz`` CLI."""
