"""CORHDA tools: corhda CLI, launcher, ros2 fallback, vision stand-in, reports, RViz markers, bag view."""
