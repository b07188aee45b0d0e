"""The compile options and the on-disk cache of the compiled kernels, in one place.

Every compiled function of limbsim is decorated through this module:

- ``njit`` is numba's, with ``cache=True`` (only a machine's first run compiles) and numpy's
  error model: a division by zero gives inf or NaN, which the integrators report as divergence
  with the state, instead of a ZeroDivisionError check on every division.
- ``kernel`` also compiles without reference counting (``_nrt=False``): the hot kernels allocate
  nothing, and skipping the atomic increments on every array argument halves the cost of a
  right-hand side; and lets LLVM fuse multiply-adds (``fastmath={"contract"}``: one rounding
  instead of two, ~8% faster; no other fast-math assumption, so NaN and inf still propagate).

numba invalidates a cached function when *its own* file changes, not when a function it inlines
from another file does. So the cache lives in a directory named after a digest of all kernel
sources (``~/.cache/limbsim/numba/<digest>``, or ``$XDG_CACHE_HOME``): editing or upgrading any of
them starts a fresh cache. A user's ``NUMBA_CACHE_DIR`` is respected.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path
from typing import Any

import llvmlite.binding as llvm
import numba

#: The sources whose compiled functions call each other: every module of the physics layer (the
#: terms' helpers are inlined into the generated code), the solvers and this one.
KERNEL_SOURCES = ("_jit.py", "physics/**/*.py", "sim/solvers.py")


def _cache_dir() -> Path:
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for pattern in KERNEL_SOURCES:
        for path in sorted(here.glob(pattern)):
            digest.update(path.relative_to(here).as_posix().encode())
            digest.update(path.read_bytes())
    digest.update(numba.__version__.encode())
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "limbsim" / "numba" / digest.hexdigest()[:16]


#: LLVM's loop vectorizer gives up on a loop that needs more than 8 run-time checks that its
#: arrays do not overlap; the batch kernels' loops over lanes read and write many arrays, so they
#: would stay scalar. The checks stay in the code: arrays that do overlap take the scalar loop.
LLVM_OPTIONS = ("-runtime-memory-check-threshold=4096", "-vectorize-memory-check-threshold=4096",
                "-memory-check-merge-threshold=4096")
for _option in LLVM_OPTIONS:
    llvm.set_option("", _option)


def _import_arraymath_without_blas_probe() -> None:
    """Import numba's array-math registry without its BLAS probe.

    numba imports ``numba.np.arraymath`` on its first compile or cache load, and that module
    probes for a BLAS by importing ``scipy.linalg`` (0.2 s, a fifth of a warm ``limbsim run``)
    only to choose how it compiles ``np.correlate`` and ``np.convolve``, which no limbsim kernel
    calls. Hiding ``scipy.linalg.cython_blas`` during that one import makes the probe fail fast;
    those two functions then use numba's own loop. Everything else that needs BLAS (``np.dot``,
    ``np.linalg``) probes again when it is compiled, and finds it. Nothing is hidden when
    ``scipy.linalg`` is already imported (the probe is then free)."""
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    name = "scipy.linalg.cython_blas"
    sys.modules[name] = None  # type: ignore[assignment]  # an import of it now fails at once
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        del sys.modules[name]


_import_arraymath_without_blas_probe()

if not os.environ.get("NUMBA_CACHE_DIR"):
    setattr(numba.config, "CACHE_DIR", str(_cache_dir()))  # noqa: B010 (not in numba's stubs)

#: CPU names (LLVM's) by the widest vector ISA they have, for a NUMBA_CPU_NAME given without
#: its features (``NUMBA_CPU_NAME=haswell NUMBA_CPU_FEATURES=`` compiles for AVX2 on any x86-64).
_AVX512_CPUS = ("skylake-avx512", "cascadelake", "cooperlake", "cannonlake", "icelake-client",
                "icelake-server", "tigerlake", "sapphirerapids", "graniterapids", "znver4",
                "znver5", "x86-64-v4")
_AVX2_CPUS = ("haswell", "broadwell", "skylake", "alderlake", "raptorlake", "znver1", "znver2",
              "znver3", "x86-64-v3")


def target_isa() -> str:
    """The widest vector instruction set the kernels are compiled for: ``AVX-512``, ``AVX2``,
    ``NEON`` or ``scalar/SSE``, from numba's target (the host, or ``NUMBA_CPU_NAME`` and
    ``NUMBA_CPU_FEATURES``). The batch lanes hold 8, 4 and 2 doubles per vector on them."""
    name = getattr(numba.config, "CPU_NAME", None) or llvm.get_host_cpu_name()
    features = getattr(numba.config, "CPU_FEATURES", None)
    if features is None:
        features = llvm.get_host_cpu_features().flatten()
    if features == "":  # the CPU name's own features
        if name in _AVX512_CPUS:
            return "AVX-512"
        return "AVX2" if name in _AVX2_CPUS else f"{name} (features unknown)"
    flags = set(features.split(","))
    if "+avx512f" in flags:
        return "AVX-512"
    if "+avx2" in flags:
        return "AVX2"
    return "NEON" if "+neon" in flags else "scalar/SSE"


_njit: Any = numba.njit  # numba's stubs do not list the private _nrt option


def njit(*args: Any, **options: Any) -> Any:
    """Decorator: numba's ``njit`` with ``cache=True`` (pass options as keywords)."""
    if args and callable(args[0]):
        return _njit(cache=True, error_model="numpy")(args[0])
    return _njit(cache=True, error_model="numpy", **options)


def kernel(**options: Any) -> Any:
    """Decorator for allocation-free hot kernels: ``njit(cache=True, _nrt=False, **options)``."""
    return _njit(cache=True, _nrt=False, error_model="numpy", fastmath={"contract"}, **options)
