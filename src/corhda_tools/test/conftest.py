"""Fixtures the corhda_tools tests share."""

from __future__ import annotations

import copy

import pytest


@pytest.fixture(scope="module")
def cfg():
    """The robustness configuration with a short benchmark (one 0.6 s cycle per run)."""
    from corhda_tools import robustness as rb

    c = copy.deepcopy(rb.load_config())
    c["scenarios"]["benchmark"]["cycles"] = 1
    return c
