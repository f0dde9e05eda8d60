"""sRGB transfer function (IEC 61966-2-1), shared by layouts, encoders and tests.

Encoding is the exact piecewise curve on float64 followed by round-to-nearest (ties up) to
8 bits; decoding 8-bit values goes through a 256-entry float64 table.
"""

from __future__ import annotations

import numpy as np

_A = 0.055
_LIN_KNEE = 0.0031308  # linear value where the curve switches from the line to the power
_ENC_KNEE = 0.04045  # the same point in encoded units


def srgb_to_linear(v: np.ndarray | float) -> np.ndarray:
    """Encoded sRGB in [0, 1] -> linear light in [0, 1] (float64, exact curve)."""
    v = np.clip(np.asarray(v, dtype=np.float64), 0.0, 1.0)
    return np.where(v <= _ENC_KNEE, v / 12.92, ((v + _A) / (1.0 + _A)) ** 2.4)


def linear_to_srgb(v: np.ndarray | float) -> np.ndarray:
    """Linear light -> encoded sRGB in [0, 1] (float64, exact curve; input clipped to [0, 1])."""
    v = np.clip(np.asarray(v, dtype=np.float64), 0.0, 1.0)
    # np.maximum keeps the power branch away from negative bases (no NaN warnings).
    power = (1.0 + _A) * np.maximum(v, _LIN_KNEE) ** (1 / 2.4) - _A
    return np.where(v <= _LIN_KNEE, 12.92 * v, power)


def linear_to_srgb8(v: np.ndarray | float) -> np.ndarray:
    """Linear light -> 8-bit sRGB, round to nearest (halves round up). Returns uint8."""
    return np.floor(linear_to_srgb(v) * 255.0 + 0.5).astype(np.uint8)


# SRGB8_TO_LINEAR[b] is the linear value of the encoded byte b (float64, exact curve).
SRGB8_TO_LINEAR: np.ndarray = srgb_to_linear(np.arange(256, dtype=np.float64) / 255.0)
SRGB8_TO_LINEAR.setflags(write=False)
SRGB8_TO_LINEAR_F32: np.ndarray = SRGB8_TO_LINEAR.astype(np.float32)
SRGB8_TO_LINEAR_F32.setflags(write=False)


def srgb8_to_linear(b: np.ndarray) -> np.ndarray:
    """8-bit sRGB (any integer array with values 0..255) -> linear float64 via the table."""
    return SRGB8_TO_LINEAR[np.asarray(b, dtype=np.uint8)]
