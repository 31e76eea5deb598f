"""Shared fixtures: every test module runs on ti.cpu, f64, with tisph's default fast-math (on; the bitwise-symmetry
test runs the CLI, which turns it off for exact sums: docs/symmetry.md). Helpers that
tests import (random_box_state) are in tests/support.py."""
import pytest

from tisph import backend


@pytest.fixture(scope="module")
def cpu64():
    """Start Taichi on the CPU in f64 for this module (ti.init wipes fields, so once per module)."""
    return backend.init("cpu", "f64")
