"""CORHDA test helpers, what the packages' tests share (corhda_testing.helpers); a test_depend only."""
