"""CORHDA vision stand-in: pick poses and the publisher that sends them as the camera would."""
