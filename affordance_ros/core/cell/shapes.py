"""The object shapes of the cell (Phase II: boxes, cylinders, spheres) and their dimensions, as
affordance_interfaces/ObjectState gives them: box (x, y, z) edge lengths; cylinder (diameter,
height), axis = body z; sphere (diameter,). All in metres."""

from __future__ import annotations

import math

import numpy as np

SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere")
DIMENSION_COUNTS = {"box": 3, "cylinder": 2, "sphere": 1}


def check_shape_dimensions(shape: str, dimensions,
                           max_size: float = math.inf) -> tuple[float, ...]:
    """Validate a shape name and its dimensions (each finite, > 0 and <= max_size [m]); returns
    the dimensions as a float tuple."""
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}; expected one of {SHAPES}")
    dims = tuple(float(d) for d in np.asarray(dimensions, dtype=float).reshape(-1))
    if len(dims) != DIMENSION_COUNTS[shape]:
        raise ValueError(f"{shape} needs {DIMENSION_COUNTS[shape]} dimension(s), got {len(dims)}")
    if not all(math.isfinite(d) and 0 < d <= max_size for d in dims):
        bounds = ("finite and > 0" if math.isinf(max_size)
                  else f"finite, > 0 and <= {max_size:g} m")
        raise ValueError(f"{shape} dimensions must be {bounds}, got {dims}")
    return dims
