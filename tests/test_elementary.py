"""The inline sin, cos and exp of the kernels against numpy (libm), in ulp, over wide ranges."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from limbsim._jit import njit
from limbsim.physics import elementary


@njit()
def _sincos_all(x, s, c):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        s[i], c[i] = elementary.sincos(x[i])


@njit()
def _sincos_bounded_all(x, s, c):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        s[i], c[i] = elementary.sincos_bounded(x[i])


@njit()
def _exp_all(x, out):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        out[i] = elementary.exp(x[i])


def _ulp_error(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """|got - want| in units of the last place of want (with a floor at the smallest normal,
    so values near zero are judged by their absolute error)."""
    scale = np.spacing(np.maximum(np.abs(want), np.finfo(float).tiny))
    return np.abs(got - want) / scale


def test_sincos_within_one_ulp_of_libm_where_the_reduction_is_exact() -> None:
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-10, 10, 200_000), rng.uniform(-1e5, 1e5, 200_000),
                        np.arange(-64, 65) * np.pi / 4, [0.0, -0.0, 1e-300, 5e-324]])
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_all(x, s, c)
    # judged against the larger of |sin|, |cos| near their zeros (absolute ~1 ulp of 1)
    assert np.max(np.abs(s - np.sin(x))) < 2.3e-16
    assert np.max(np.abs(c - np.cos(x))) < 2.3e-16
    big = np.abs(np.sin(x)) > 0.5
    assert np.max(_ulp_error(s[big], np.sin(x[big]))) <= 1.0
    assert np.max(_ulp_error(c[~big], np.cos(x[~big]))) <= 1.0


def test_sincos_beyond_the_reduction_limit_and_of_nonfinite_inputs_is_libms() -> None:
    x = np.array([2e5, -3.7e9, 1e300, np.inf, -np.inf, np.nan])
    s, c = np.empty_like(x), np.empty_like(x)
    with np.errstate(invalid="ignore"):
        _sincos_all(x, s, c)
        np.testing.assert_array_equal(s, np.sin(x))
        np.testing.assert_array_equal(c, np.cos(x))


def test_the_vectorizable_sincos_equals_sincos_and_is_nan_beyond_its_range() -> None:
    x = np.concatenate([np.random.default_rng(2).uniform(-1e5, 1e5, 100_000),
                        np.arange(-64, 65) * np.pi / 4, [1e5, -1e5]])
    s, c, sb, cb = (np.empty_like(x) for _ in range(4))
    _sincos_all(x, s, c)
    _sincos_bounded_all(x, sb, cb)
    np.testing.assert_array_equal(sb, s)
    np.testing.assert_array_equal(cb, c)
    far = np.array([1.0000001e5, -3e7, np.inf, np.nan])
    sb, cb = np.empty_like(far), np.empty_like(far)
    _sincos_bounded_all(far, sb, cb)
    assert np.isnan(sb).all() and np.isnan(cb).all()


def test_exp_within_two_ulp_of_libm_over_its_whole_range() -> None:
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-5, 5, 200_000), rng.uniform(-745, 709.78, 200_000),
                        np.arange(-64, 65) * np.log(2) / 32, [0.0, -0.0, 1e-300]])
    got = np.empty_like(x)
    _exp_all(x, got)
    want = np.exp(x)
    normal = want >= np.finfo(float).tiny
    assert np.max(_ulp_error(got[normal], want[normal])) <= 2.0
    # subnormal results: absolute error within a few of the smallest subnormals
    assert np.max(np.abs(got[~normal] - want[~normal])) <= 4 * 5e-324


@pytest.mark.parametrize(("x", "want"), [(709.78, np.exp(709.78)), (710.0, np.inf),
                                         (-746.0, 0.0), (-745.0, np.exp(-745.0)),
                                         (np.inf, np.inf), (-np.inf, 0.0)])
def test_exp_at_the_ends_of_its_range(x: float, want: float) -> None:
    got = np.empty(1)
    _exp_all(np.array([x]), got)
    assert got[0] == want


def test_exp_of_nan_is_nan() -> None:
    got = np.empty(1)
    _exp_all(np.array([np.nan]), got)
    assert np.isnan(got[0])


_AVX2_PROBE = """
import re
import numpy as np
from limbsim._jit import kernel
from limbsim.physics import elementary

@kernel()
def lanes(x, out):
    for l in range(x.shape[0]):
        s, c = elementary.sincos_bounded(x[l])
        out[l] = elementary.exp(s) + c

x = np.linspace(-3, 3, 64)
lanes(x, np.empty(64))
asm = "\\n".join(lanes.inspect_asm().values())
print(len(re.findall(r"\\bvcvtt[sp]d2(si|qq)", asm)),
      len(re.findall(r"\\bvfn?m(add|sub)\\d+pd\\s[^\\n]*ymm", asm)), len(re.findall("zmm", asm)))
"""


def test_the_lane_functions_vectorize_on_avx2_without_int_conversions(tmp_path: Path) -> None:
    """Compiled for Haswell (AVX2, no AVX-512): a loop over lanes of sincos_bounded and exp has
    no double-to-int conversion (packed only with AVX-512DQ: LLVM would take the loop apart) and
    its multiply-adds are on 4-double ymm registers (issue #18)."""
    env = dict(os.environ, NUMBA_CPU_NAME="haswell", NUMBA_CPU_FEATURES="",
               NUMBA_CACHE_DIR=str(tmp_path))
    probe = tmp_path / "probe.py"  # a file: numba caches no function of a -c string
    probe.write_text(_AVX2_PROBE)
    out = subprocess.run([sys.executable, str(probe)], env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    conversions, packed_fma, zmm = (int(v) for v in out)
    assert conversions == 0
    assert packed_fma >= 20  # sin, cos and exp polynomials, 4 lanes a vector
    assert zmm == 0  # the probe really compiled for AVX2
