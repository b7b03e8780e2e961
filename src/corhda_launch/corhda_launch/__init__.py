"""CORHDA launcher: scenarios and the graph table, the launcher (processes or composed), lifecycle, env."""
