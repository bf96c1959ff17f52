"""What users do with any benchmark problem, above the problems: sweep, tune, baseline/check."""
