"""Random draws of a swept key: the distributions of ``[sample.<key>]`` and their reproducible
PCG64 streams, inverse-CDF mapped (see :mod:`limbsim.sweep` for the definitions)."""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Distribution:
    """A random draw of one scenario key (see the module docstring for the inverse CDFs).

    Attributes
    ----------
    key
        The dotted scenario key.
    dist
        ``normal``, ``uniform``, ``loguniform`` or ``choice``.
    params
        The distribution's parameters (mean, sd, min, max; low, high; values, weights).
    """

    key: str
    dist: str
    params: Mapping[str, Any]

    def uniforms(self, seed: int, lo: int, hi: int) -> np.ndarray:
        """Uniforms u in (0, 1) of draws ``lo`` .. ``hi - 1`` of this key's stream."""
        bitgen = np.random.PCG64(np.random.SeedSequence([int(seed), zlib.crc32(self.key.encode())]))
        bitgen.advance(int(lo))
        u = np.random.Generator(bitgen).random(int(hi - lo))
        return u + 2.0**-54  # [0, 1) -> (0, 1): the inverse normal CDF stays finite

    def draw(self, seed: int, lo: int, hi: int) -> np.ndarray:
        """Values of draws ``lo`` .. ``hi - 1`` (float64, or the choice values' type)."""
        u = self.uniforms(seed, lo, hi)
        p = self.params
        if self.dist == "uniform":
            return float(p["low"]) + u * (float(p["high"]) - float(p["low"]))
        if self.dist == "loguniform":
            a, b = math.log(float(p["low"])), math.log(float(p["high"]))
            return np.exp(a + u * (b - a))
        if self.dist == "normal":
            from scipy.special import ndtr, ndtri

            mean, sd = float(p["mean"]), float(p["sd"])
            a = float(ndtr((float(p["min"]) - mean) / sd)) if "min" in p else 0.0
            b = float(ndtr((float(p["max"]) - mean) / sd)) if "max" in p else 1.0
            x = mean + sd * ndtri(a + u * (b - a))
            if "min" in p:
                x = np.maximum(x, float(p["min"]))  # rounding at the truncation points only
            if "max" in p:
                x = np.minimum(x, float(p["max"]))
            return np.asarray(x, dtype=np.float64)
        values = _column_array(list(p["values"]))
        weights = np.asarray(p.get("weights", [1.0] * len(values)), dtype=float)
        cum = np.cumsum(weights) / weights.sum()
        idx = np.minimum(np.searchsorted(cum, u, side="right"), len(values) - 1)
        return values[idx]


def _column_array(values: Sequence[Any]) -> np.ndarray:
    """Values of one key as a typed array: bool, int64, float64 or object (strings)."""
    if all(isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=np.int64)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=np.float64)
    return np.asarray(values, dtype=object)
