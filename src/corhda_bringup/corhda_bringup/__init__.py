"""CORHDA bringup: launch files, per-node params files and the scenarios."""
