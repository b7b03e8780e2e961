"""CORHDA offline evaluation: harness, metrics, reports, validation, robustness, commissioning, calibration."""
