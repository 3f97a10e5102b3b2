"""The compiled CSV formatter writes exactly Python's '%.17g' (and '%d') text."""
from __future__ import annotations

import numpy as np
import pytest

from dep_core.io._csvfmt import format_table


def python_text(data, fmt):
    return "".join(fmt % tuple(r) for r in data.tolist()).encode("ascii")


def awkward_values(rng):
    """Values across the fast range and past it, round-half-even ties of the 18th digit,
    the %g layout's edges (1e-4 .. 1e-5, 1e16 .. 1e17), zeros, infinities, NaN, subnormals."""
    n = 20000
    ties = [(2 * k + 1) / 2.0**j for k in range(100) for j in range(50, 62)]  # exact binaries
    edges = [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 2.2250738585072014e-308,
             1.7976931348623157e308, 1e-11, 9.9999999999999994e-12, 1e-5, 1e-4, 9.9999e-5,
             0.001, 0.1, 0.5, 1.0, 1e16, 9.999999999999999e16, 1e17, 123456789012345678.0,
             0.30000000000000004, 2.0**53 + 2, -1.5, 99999999999999999.0]
    return np.concatenate([rng.random(n), 1 + rng.random(n) * 1e-6,
                           10.0 ** rng.uniform(-14, 19, n) * rng.choice([-1, 1], n),
                           rng.integers(0, 2**53, n).astype(float), ties, edges])


def test_floats_are_pythons_percent_17g_to_the_character():
    vals = awkward_values(np.random.default_rng(0))
    vals = np.resize(vals, (len(vals) // 5 + 1) * 5).reshape(-1, 5)
    fmt = ",".join(["%.17g"] * 5) + "\n"
    assert format_table(vals, False, fmt) == python_text(vals, fmt)


def test_an_integer_first_column_and_rows_python_must_format():
    rng = np.random.default_rng(1)
    data = np.column_stack([np.arange(300.0), rng.random(300), rng.random(300)])
    data[7, 2] = 1e-300  # below the kernel's range: Python formats row 7
    data[9, 1] = 3e200
    fmt = "%d,%.17g,%.17g\n"
    got = format_table(data, True, fmt)
    assert got == python_text(data, fmt)
    back = np.array([[float(x) for x in line.split(",")] for line in got.decode().split()])
    assert np.array_equal(back, data)  # and so it round-trips float64 exactly


@pytest.mark.parametrize("rows", [0, 1])
def test_tiny_tables(rows):
    data = np.full((rows, 2), 0.25)
    assert format_table(data, False, "%.17g,%.17g\n") == b"0.25,0.25\n" * rows
