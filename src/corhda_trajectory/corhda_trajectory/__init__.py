"""CORHDA trajectory node: pick poses in, planned trajectory chunks out (maths in corhda_kinematics)."""
