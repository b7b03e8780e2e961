"""CORHDA tools: the corhda CLI (every package's sub-commands), the demo, the Foxglove snapshot, slow_day."""
