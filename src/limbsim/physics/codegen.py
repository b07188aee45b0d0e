"""Compiled kernels per model structure: :mod:`limbsim.physics.kernels` with a generated right-hand side.

:func:`kernels` returns the module of kernels (``integrate_fixed``, ``joint_signals``,
``run_chunk``, ``signals_chunk``, ``rhs``, the energy account) for a
:class:`limbsim.physics.model.Structure` and a fixed-step method. Its source is the template
:mod:`limbsim.physics.kernels` with that structure's generated functions
(:func:`limbsim.physics.generator.module_source`) and the method's step written in place of its
marked block. numba compiles a function on its first call together with everything it calls, so
one copy per method keeps a run from compiling the method it does not use (~1.2 s of a cold
start); the functions that do not depend on the method are taken from the ``rk4`` copy
(:data:`DEFAULT_METHOD`), so they compile once.

The source is written once into the JIT cache directory (``<cache>/compiled/``, named after the
structure and method), so numba's on-disk cache keeps its compiled code across processes like
that of any other module: only a machine's first run of a structure compiles, and
:func:`compiling_alongside` lets that run compile on two cores. The directory is per digest of
the kernel sources (:mod:`limbsim._jit`), so editing the generator or the template starts
afresh.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType
from typing import Any

import numba

from limbsim.physics import generator
from limbsim.physics.model import KernelModel, Structure

#: The template's block that each compiled copy replaces by its generated code.
BEGIN, END = "# <generated>\n", "# </generated>\n"

#: The step functions of the template (single run, lanes) for each fixed-step method of
#: :data:`limbsim.physics.methods.FIXED_STEP`.
STEPS = {"rk4": ("step_rk4", "step_rk4_lanes"),
         "semi-implicit-euler": ("step_semi_implicit_euler", "step_semi_implicit_euler_lanes")}
#: The copy whose method-independent functions (signals, torques, the adaptive solvers' rhs)
#: every caller uses.
DEFAULT_METHOD = "rk4"

#: The logger of the compile notices (the command line shows its INFO lines on stderr).
log = logging.getLogger("limbsim")

_loaded: dict[tuple[Structure, str], ModuleType] = {}
#: Copies this process wrote: new on this machine (or its cache), so nothing of them is cached.
_written: set[tuple[Structure, str]] = set()
_lock = threading.Lock()


def module_source(structure: Structure, method: str = DEFAULT_METHOD) -> str:
    """The source of the kernels module of ``structure`` integrated by ``method``."""
    if method not in STEPS:
        raise ValueError(f"method {method!r} has no fixed-step kernels; choose one of "
                         f"{', '.join(STEPS)}")
    template = (Path(__file__).with_name("kernels.py")).read_text()
    if template.count(BEGIN) != 1 or template.count(END) != 1:
        raise RuntimeError("limbsim/physics/kernels.py must hold the generated block's markers once")
    head, rest = template.split(BEGIN)
    tail = rest.split(END)[1]
    generated = generator.module_source(structure)
    step, step_lanes = STEPS[method]
    generated += f"\n\nstep, step_lanes = {step}, {step_lanes}\n"
    return head + generated + tail


def kernels(structure: Structure, method: str = DEFAULT_METHOD) -> ModuleType:
    """The compiled kernels of ``structure`` integrated by fixed-step ``method`` (generated,
    written and imported once per process; numba compiles each function on its first call or
    loads it from its cache)."""
    mod = _loaded.get((structure, method))
    if mod is not None:
        return mod
    with _lock:  # threads of one process (the app's workers) load one module object
        mod = _loaded.get((structure, method))
        return mod if mod is not None else _load(structure, method)


def _module_name(structure: Structure, method: str) -> str:
    return f"limbsim_kernels_{structure.key()}-{method}"


def cache_root() -> Path:
    """numba's disk cache directory (per digest of the kernel sources, :mod:`limbsim._jit`)."""
    return Path(getattr(numba.config, "CACHE_DIR"))  # noqa: B009 (not in numba's stubs)


def cached(structure: Structure, method: str, function: str) -> bool:
    """Whether numba's disk cache holds ``function`` of the kernels of ``structure`` integrated
    by ``method`` (its index file, in the cache's folder for ``compiled/``)."""
    name = _module_name(structure, method)
    return any(cache_root().glob(f"compiled_*/{name}.{function}-*.nbi"))


@contextmanager
def compile_notice(structure: Structure, method: str, dispatcher: Any) -> Iterator[None]:
    """Around a call of compiled ``dispatcher`` of these kernels: if it has not run in this
    process and numba's cache holds no compiled code of it, log (INFO, logger ``limbsim``) that
    it compiles, and after the body how long that took, so that a first run does not keep
    anyone waiting in silence."""
    if dispatcher.signatures or cached(structure, method, dispatcher.py_func.__name__):
        yield
        return
    log.info("compiling the kernels of this model (%s, %s; the first run on this machine "
             "only) ...", structure.key(), method)
    start = time.perf_counter()
    yield
    log.info("compiled in %.1f s; later runs load them from %s", time.perf_counter() - start,
             cache_root())


def _load(structure: Structure, method: str) -> ModuleType:
    """Generate, write (if it changed) and import the kernels module of ``structure``."""
    source = module_source(structure, method)
    name = _module_name(structure, method)
    directory = cache_root() / "compiled"
    path = directory / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        # written atomically: a parallel process sees the old file or the whole new one
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(source)
        os.replace(tmp, path)
        _written.add((structure, method))
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    _loaded[(structure, method)] = mod
    return mod


def kernels_for(km: KernelModel, method: str = DEFAULT_METHOD) -> ModuleType:
    """The compiled kernels of kernel model ``km``."""
    return kernels(Structure.of(km), method)


#: How long a parent waits for a child of :func:`compiling_alongside`, s (its compile takes a
#: few seconds; a child stuck on a lock inherited from the fork must not hang the parent).
ALONGSIDE_TIMEOUT_S = 120.0


@contextmanager
def compiling_alongside(structure: Structure, warm: Callable[[], object]) -> Iterator[None]:
    """Run ``warm`` in a forked child process while the body runs, if this process has just
    written the kernels of ``structure`` (so none of them is cached yet).

    numba compiles with a global lock, so one process compiles on one core. On a machine's
    first run of a structure the body compiles the integrator while the child compiles what
    ``warm`` calls (the result's signal kernels, 1.8 s of a cold ``limbsim run``) into the
    shared on-disk cache, from which the parent then loads them. Waits for the child at the
    end; its failure only means the parent compiles for itself. Does nothing on a warm cache,
    off Linux, or with other threads running (a fork copies no thread but their locks)."""
    kernels(structure)
    key = (structure, DEFAULT_METHOD)
    if key not in _written or not sys.platform.startswith("linux") or (
            threading.active_count() > 1):
        yield
        return
    _written.discard(key)
    pid = os.fork()
    if pid == 0:  # the child: compile, cache, leave without running the parent's exit handlers
        code = 1
        try:
            warm()
            code = 0
        finally:
            os._exit(code)
    try:
        yield
    finally:
        _wait(pid, ALONGSIDE_TIMEOUT_S)


def _wait(pid: int, timeout: float) -> None:
    """Reap child ``pid``, killing it if it has not ended within ``timeout`` s."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        done, _ = os.waitpid(pid, os.WNOHANG)
        if done:
            return
        time.sleep(0.005)
    os.kill(pid, 9)
    os.waitpid(pid, 0)
