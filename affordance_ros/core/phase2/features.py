"""The Phase II entity feature vector f = (C, V, P, S) and its effect channels, in one place.

Layout (ENTITY_LENGTH = 32 = 1 + FEATURE_LENGTH): the convolved touch C (`/tactile/signal`
`convolved`) prepended to the 31-entry object vector of `core.perception.features`:

    [0]       tactile     C, convolved touch of the hand
    [1]       visibility  1 = object seen, 0 = not (then [1:32] are all 0)
    [2:5]     position    object centre x, y, z [m], camera optical frame
    [5:32]    shape       3 surfaces x (a, w, h, mu[3], sigma[3])

The effect of a behaviour is f_after - f_before in the same layout; the effect channels of the
paper's Algorithm 2 are slices of it (CHANNELS). The predictor input is (f0, alpha).
"""

from __future__ import annotations

import numpy as np

from affordance_ros.core.perception.features import FEATURE_LENGTH, HEADER_LENGTH
from affordance_ros.core.perception.features import feature_names as object_feature_names

TACTILE_INDEX = 0
VISIBILITY_INDEX = 1
ENTITY_LENGTH = 1 + FEATURE_LENGTH  # 32

# Channel name -> slice of the entity / effect vector (Algorithm 2 clusters each separately).
CHANNELS: dict[str, slice] = {
    "visibility": slice(VISIBILITY_INDEX, VISIBILITY_INDEX + 1),
    "tactile": slice(TACTILE_INDEX, TACTILE_INDEX + 1),
    "position": slice(2, 1 + HEADER_LENGTH),
    "shape": slice(1 + HEADER_LENGTH, ENTITY_LENGTH),
}
CHANNEL_ORDER = ("visibility", "tactile", "position", "shape")


def entity_feature_names() -> list[str]:
    """One name per entry: tactile_C, visibility, pos_x, ..., s2_sigma_z."""
    return ["tactile_C", *object_feature_names()]


def entity_vector(convolved_touch: float, object_features) -> np.ndarray:
    """f = (C, object features) as float64 (ENTITY_LENGTH,); raises ValueError on a wrong
    length or non-finite values."""
    obj = np.asarray(object_features, dtype=np.float64).reshape(-1)
    if obj.shape[0] != FEATURE_LENGTH:
        raise ValueError(f"object features have {obj.shape[0]} entries, expected "
                         f"{FEATURE_LENGTH}")
    f = np.concatenate([[float(convolved_touch)], obj])
    if not np.all(np.isfinite(f)):
        raise ValueError("entity features contain NaN or inf")
    return f


def check_entity_matrix(x, name: str = "features") -> np.ndarray:
    """(n, ENTITY_LENGTH) float64 view of x, or ValueError naming the problem."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != ENTITY_LENGTH:
        raise ValueError(f"{name} must be (n, {ENTITY_LENGTH}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contain NaN or inf")
    return arr
