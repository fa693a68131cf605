"""The output time grid shared by the native integrators (reference and compiled engines)."""

from __future__ import annotations

import numpy as np


def output_grid(t_end: float, period: float) -> np.ndarray:
    """0, period, 2 period, ... up to and including t_end when it is a multiple (to 1e-9 of a period)."""
    t = period * np.arange(int(np.floor(t_end / period + 1e-9)) + 1)
    return np.minimum(t, t_end)


__all__ = ["output_grid"]
