"""Validating values as they enter flipopt's frozen dataclasses."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from flipopt.errors import InvalidValueError


def finite_array(values: ArrayLike, name: str, shape: tuple[int, ...], unit: str = "") -> np.ndarray:
    """``values`` as a read-only float array of ``shape``; InvalidValueError naming ``name`` (and its
    ``unit``) when it is not numbers, has another shape or holds NaN or inf."""
    units = f" [{unit}]" if unit else ""
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be numbers{units}, got {values!r:.80}") from exc
    if arr.shape != shape:
        raise InvalidValueError(f"{name} must have shape {shape}{units}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidValueError(f"{name} must be finite{units}, got {arr.tolist()!r:.200}")
    arr.setflags(write=False)
    return arr


def random_seed(seed: object, name: str = "seed") -> int:
    """``seed`` of ``np.random.default_rng`` as an int; InvalidValueError naming ``name`` unless it is a
    non-negative integer (numpy refuses negative seeds)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidValueError(f"{name} must be a non-negative integer (a random generator's seed), got {seed!r}")
    return int(seed)
