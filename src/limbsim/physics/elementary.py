"""Double-precision sin, cos and exp as inline code for the compiled kernels.

libm's functions are opaque calls: 10-17 ns for a sin and a cos here, and every call makes the
caller spill all its floating-point registers (none survive a call in the x86-64 ABI), which
costs the unrolled right-hand sides as much again. These versions are inlined:

- :func:`sincos`: both at once, Cody-Waite range reduction by multiples of pi/2 and the minimax
  polynomials of fdlibm's ``__kernel_sin`` / ``__kernel_cos`` (Sun Microsystems, freely
  distributable), accurate to about 1 ulp on [-pi/4, pi/4]. Arguments beyond
  ``REDUCTION_LIMIT`` fall back to libm, where a three-part pi/2 no longer reduces exactly.
- :func:`exp`: x = (32 m + j) ln2/32 + r with |r| <= ln2/64 (Cody-Waite, fdlibm's two-part ln 2),
  exp x = 2^m 2^(j/32) p(r) with a table of 2^(j/32) and the degree-6 Taylor polynomial of
  exp r (truncation below 4e-18 relative); overflow to inf above ``EXP_MAX``, 0 below
  ``EXP_MIN``, NaN kept.

Both are tested against numpy over a wide range (tests/test_elementary.py): within 2 ulp.
"""

from __future__ import annotations

import numpy as np

from limbsim._jit import njit

#: |x| above which the three-part reduction is not exact and libm is used instead.
REDUCTION_LIMIT = 1.0e5

_TWO_OVER_PI = 6.36619772367581382433e-01
#: 1.5 * 2^52: (y + _ROUND) - _ROUND is y rounded to the nearest integer for |y| < 2^51, as
#: two additions (np.round is a call, which stops a loop over lanes from vectorizing)
_ROUND = 6755399441055744.0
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
    """(sin x, cos x), accurate to ~1 ulp for |x| <= REDUCTION_LIMIT, libm's beyond."""
    if not abs(x) <= REDUCTION_LIMIT:  # also NaN
        return np.sin(x), np.cos(x)
    k, s, c = _sincos_reduced(x)
    # the quadrant k mod 4 by branches: a simulated angle keeps its quadrant for many steps, so
    # they are predicted (faster than the selects of sincos_bounded)
    quadrant = int(k) & 3
    if quadrant == 0:
        return s, c
    if quadrant == 1:
        return c, -s
    if quadrant == 2:
        return -s, -c
    return -c, s


@njit(inline="always")
def sincos_bounded(x):  # type: ignore[no-untyped-def]
    """:func:`sincos` without the libm call and with the quadrant by selects, which keeps a loop
    over lanes vectorizable: the same values, and NaN beyond REDUCTION_LIMIT (the batch kernels
    rerun such a lane with :func:`sincos`)."""
    k, s, c = _sincos_reduced(x)
    quadrant = int(k) & 3
    swap = (quadrant & 1) == 1
    sin_x = c if swap else s
    cos_x = s if swap else c
    sin_x = -sin_x if (quadrant & 2) == 2 else sin_x
    cos_x = -cos_x if ((quadrant + 1) & 2) == 2 else cos_x
    inside = abs(x) <= REDUCTION_LIMIT
    return (sin_x if inside else np.nan), (cos_x if inside else np.nan)


@njit(inline="always")
def _sincos_reduced(x):  # type: ignore[no-untyped-def]
    """(k, sin r, cos r) for x = k pi/2 + r, |r| <= pi/4 (|x| <= REDUCTION_LIMIT)."""
    k = (x * _TWO_OVER_PI + _ROUND) - _ROUND
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    r = r - k * _PIO2_3T
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    return k, s, c


#: exp overflows above this (the largest x with a finite exp x) and is 0 below EXP_MIN.
EXP_MAX = 7.09782712893383973096e02
EXP_MIN = -7.45133219101941108420e02
_INV_L = 32.0 / np.log(2.0)
# ln 2 / 32 in two parts (fdlibm's ln2_hi has 32 significant bits, so k * _L_HI is exact)
_L_HI = 6.93147180369123816490e-01 / 32.0
_L_LO = 1.90821492927058770002e-10 / 32.0
#: 2^(j/32), j = 0..31, and 2^e for e in [_POW2_LO, 513] (two factors reach 2^-1075..2^1024).
_EXP2_J = np.exp2(np.arange(32) / 32.0)
_POW2_LO = -540
_POW2 = np.ldexp(1.0, np.arange(_POW2_LO, 514))


@njit(inline="always")
def exp(x):  # type: ignore[no-untyped-def]
    """e^x, within 2 ulp of libm's over the whole range."""
    if not EXP_MIN <= x <= EXP_MAX:
        if x > EXP_MAX:
            return np.inf
        return 0.0 if x < EXP_MIN else x  # x is NaN
    k = (x * _INV_L + _ROUND) - _ROUND
    r = (x - k * _L_HI) - k * _L_LO
    p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0
                                                                          + r * (1.0 / 720.0))))))
    ki = int(k)
    m = ki >> 5
    half = m >> 1
    return p * _EXP2_J[ki & 31] * _POW2[half - _POW2_LO] * _POW2[m - half - _POW2_LO]
