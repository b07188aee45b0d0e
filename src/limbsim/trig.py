"""Branch-light double-precision sine and cosine for the compiled kernels.

libm's sin and cos are opaque calls (10-17 ns each here, and they block vectorization); the
chain dynamics needs n of each per right-hand side. This module computes both at once with
Cody-Waite range reduction by multiples of pi/2 and the minimax polynomials of fdlibm's
``__kernel_sin`` / ``__kernel_cos`` (Sun Microsystems, freely distributable), which are accurate
to about 1 ulp on [-pi/4, pi/4]. Arguments beyond ``REDUCTION_LIMIT`` fall back to libm, where a
three-part pi/2 no longer reduces exactly. Accuracy is tested against numpy over a wide range.
"""

from __future__ import annotations

import numpy as np

from limbsim._jit import njit

#: |x| above which the three-part reduction is not exact and libm is used instead.
REDUCTION_LIMIT = 1.0e5

_TWO_OVER_PI = 6.36619772367581382433e-01
# pi/2 split in three parts; the first two have trailing zero bits so k * part is exact.
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32

_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10

_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@njit(inline="always")
def sincos(x):  # type: ignore[no-untyped-def]
    """(sin x, cos x), accurate to ~1 ulp for |x| <= REDUCTION_LIMIT."""
    if not abs(x) <= REDUCTION_LIMIT:  # also NaN
        return np.sin(x), np.cos(x)
    k = np.round(x * _TWO_OVER_PI)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    r = r - k * _PIO2_3T
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    quadrant = int(k) & 3
    if quadrant == 0:
        return s, c
    if quadrant == 1:
        return c, -s
    if quadrant == 2:
        return -s, -c
    return -c, s
