"""CORHDA tools: the corhda CLI, the demo, the offline evaluation (harness, validation, robustness, reports)."""
