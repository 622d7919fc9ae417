"""Checked conversion of user input (trajectory points, commands, poses) to numpy vectors."""

from __future__ import annotations

import numpy as np


def finite_vector(values, n: int, what: str) -> np.ndarray:
    """`values` as a flat float array of exactly `n` finite numbers; ValueError naming `what`
    otherwise."""
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: not a list of numbers") from None
    if arr.size != n:
        raise ValueError(f"{what}: expected {n} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: contains NaN or inf")
    return arr
