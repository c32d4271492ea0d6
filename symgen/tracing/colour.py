"""sRGB encoding of linear colours (the sky and the images share it)."""

from __future__ import annotations

import numpy as np


def linear_to_srgb(linear) -> np.ndarray:
    """sRGB transfer function: linear [0,1] -> encoded [0,1].  Clips; non-finite -> 0."""
    x = np.asarray(linear, dtype=np.float64)
    x = np.where(np.isfinite(x), x, 0.0)
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def srgb_to_linear(encoded) -> np.ndarray:
    """Inverse sRGB transfer function: encoded [0,1] -> linear [0,1]."""
    x = np.clip(np.asarray(encoded, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4))
