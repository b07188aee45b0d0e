"""Parameter sweeps and populations: many runs of one scenario, metrics to Parquet, resumable.

A sweep is a base scenario plus a grid and/or random draws over any scenario keys. Each run's
parameters and metrics (final state, pendulum metrics, peak torques, settle time, status) are
written to Parquet in chunks; each chunk file is written atomically (a temporary file, then
:func:`os.replace`), so an interrupted sweep resumes without redoing any finished chunk and loses
no row. By default the sweep runs in this process on all cores through
:class:`limbsim.sim.batch.Batch` (the single-run kernel, in parallel over variants); with a
``dask.distributed`` scheduler the chunks are tasks of the cluster and this process only writes
the files.

    limbsim sweep SPEC.toml --out DIR [--workers N | --scheduler tcp://HOST:PORT]

The SPEC format
---------------
A TOML file; every key is checked before any run, and a mistake is an
:class:`~limbsim.errors.InputError` naming the key (``grid.joints.knee.passive.c``,
``sample.subject.mass_kg.sd``, ``output.chunk_size``)::

    base = "knee-pendulum"          # a built-in scenario or a TOML path (relative to this file)
    description = "..."             # optional, one line
    set = ["simulation.duration_s=5"]   # optional key=value overrides of the base (as --set)
    seed = 1                        # integer >= 0 (default 0): the random draws' seed
    samples = 1000                  # number of random draws (needs [sample])

    [sample."subject.mass_kg"]      # one table per drawn key (quote the dotted key)
    dist = "normal"                 # normal: mean, sd, optional min and max (truncated normal)
    mean = 75.0
    sd = 12.0
    min = 45.0
    max = 120.0

    [sample."subject.height_m"]
    dist = "uniform"                # uniform: low, high; loguniform: low, high (> 0)
    low = 1.55
    high = 1.95

    [sample."subject.segments"]
    dist = "choice"                 # choice: values, optional weights (>= 0, not all 0)
    values = ["winter", "de-leva-male"]
    weights = [3, 1]

    [grid]                          # every combination of these lists (the last key fastest)
    "joints.knee.passive.c" = [0.2, 0.4, 0.8]

    [output]
    chunk_size = 10000              # runs per Parquet file (1 to 1,000,000)
    metrics = ["final_state", "pendulum", "peak_torques", "settle_time"]   # default: all that apply
    sample_interval_s = 0.01        # trajectories kept every 10 ms for the metrics
    settle_velocity_deg_s = 0.5     # settle threshold (default: the base's [simulation] values)
    settle_time_s = 0.5

Runs. With a grid of G points and ``samples = S`` there are G x S runs: every grid point is run
with the same S draws (common random numbers, so that grid points are compared on the same
population). Run ``r`` is grid point ``r // S`` and draw ``r % S``; without a grid there are S
runs, without samples G runs. ``[sample.<key>]`` tables may also be nested TOML tables
(``[sample.subject.mass_kg]``), and ``[grid]`` keys nested tables.

Random draws are reproducible and independent of the chunking, of the workers and of the other
keys: draw ``s`` of key ``k`` is the ``s``-th output of a PCG64 stream (O'Neill 2014, "PCG: a
family of simple fast space-efficient statistically good algorithms for random number
generation", HMC-CS-2014-0905) seeded with ``SeedSequence([seed, crc32(k)])`` (one 53-bit
uniform ``u`` per draw, reached by ``PCG64.advance``), mapped through the inverse CDF (Devroye
1986, Non-Uniform Random Variate Generation, sec. II.2): uniform ``low + u (high - low)``;
loguniform
``exp(ln low + u ln(high/low))``; truncated normal
``mean + sd Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))`` with a, b the standardized min and max;
choice the value whose cumulative weight interval contains ``u``.

Checks before any run: unknown keys of the spec, empty or mixed-type grids, unknown
distributions and bad parameters, and every value a key takes (each grid value, each choice, and
the smallest and largest draw of every continuous key, found in one pass over the draws) put
into the base scenario and validated by :func:`limbsim.model.scenario.scenario_from_dict`, which names
the scenario key and its allowed range. ``model``, ``simulation.save_every`` and
``simulation.settle`` cannot be swept (the sweep sets the last two itself: trajectories are kept
every ``sample_interval_s`` and every run goes to the end).

How keys are run
----------------
Keys the batch kernel varies per variant -- ``subject.mass_kg``, ``subject.height_m``,
``initial.<joint>_deg``, ``initial.<joint>_vel_deg_s``, ``joints.<joint>.passive.{c, k1, k2, k3,
k4, phi1_deg, phi2_deg}`` and ``joints.<joint>.active.{kp, kd, offset_deg, amplitude_deg,
frequency_hz, phase_deg, torque_limit_n_m}`` -- go into one :meth:`limbsim.sim.batch.Batch.run` call
per chunk (split by a memory budget, :data:`MEMORY_BUDGET_BYTES`). Every other key (the
segment table, gravity, the muscle, the integrator, ...) changes the model itself: a chunk's runs
are grouped by those keys' values and each group is one batch call. Scenarios without a batch
path (the adaptive integrators DOP853 / Radau / LSODA, the two-angle ``knee-spherical`` model) run
one at a time through :func:`limbsim.sim.simulation.run`. :meth:`SweepPlan.describe` says which
path each key takes.

Metrics
-------
Computed across the whole batch from the saved (decimated) trajectories, never with a per-run
scipy call (see :func:`pendulum_metrics_batch` and :func:`settle_times` with numpy, and
:func:`limbsim.sim.batch.batch_torques` compiled). Columns of the Parquet files, in order: ``run``
(0 .. N-1), one column per swept key (named by the dotted key), ``status`` (``completed``,
``diverged``, ``singular``, ``invalid``), then

- ``final_state``: ``final_<joint>_deg``, ``final_<joint>_vel_deg_s`` (for a run that stopped
  early: the last good state);
- ``pendulum`` (the seated knee without a muscle): ``pendulum_<name>`` for the names of
  :data:`PENDULUM_COLUMNS`, defined as in :func:`limbsim.analysis.pendulum.pendulum_metrics`;
- ``peak_torques``: ``peak_<joint>_<term>_torque_n_m`` = max over the saved samples of |tau| for
  the terms passive (elastic + damping), gravity, active (PD, when the scenario has one),
  coupled (Riener & Edrich), muscle (when present) and net (their sum);
- ``settle_time``: ``settle_time_s``, the first saved time after which every joint speed stays
  below ``settle_velocity_deg_s`` to the end of the run, provided at least ``settle_time_s``
  remains (else NaN: not settled within the run).

Every metric is float64 and NaN where it is undefined (no flexion peak, fewer than two peaks for
a period) or the run did not complete.

Files: ``DIR/sweep.json`` (the spec, its digest, the number of runs and chunks, the columns),
``DIR/runs/part-NNNNNN.parquet`` (one per chunk); read them back with :func:`read_sweep`.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import sys
import time
import tomllib
import warnings
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from limbsim.errors import InputError, LimbsimError

#: The metric groups of ``[output] metrics``.
METRICS = ("final_state", "pendulum", "peak_torques", "settle_time")
#: Default runs per Parquet chunk.
DEFAULT_CHUNK_SIZE = 10_000
#: Largest allowed chunk size.
MAX_CHUNK_SIZE = 1_000_000
#: Default interval at which trajectories are kept for the metrics, s.
DEFAULT_SAMPLE_INTERVAL_S = 0.01
#: Bytes of trajectories (and of the arrays derived from them) held at once by one batch call;
#: bounds the memory whatever the number of runs and the chunk size.
MEMORY_BUDGET_BYTES = 256 * 2**20
#: Smallest prominence of a counted pendulum peak, deg (as
#: :func:`limbsim.analysis.pendulum.pendulum_metrics`).
MIN_PEAK_PROMINENCE_DEG = 0.5
#: Most peaks of each kind kept per run by :func:`pendulum_metrics_batch` (counts are exact).
MAX_PEAKS = 64
#: Pendulum metric names (columns ``pendulum_<name>``), as in
#: :class:`limbsim.analysis.pendulum.PendulumMetrics`.
PENDULUM_COLUMNS = ("start_deg", "rest_deg", "first_flexion_peak_deg", "first_flexion_peak_time_s",
                    "first_extension_peak_deg", "first_extension_peak_time_s",
                    "first_swing_amplitude_deg", "plateau_deg", "relaxation_index",
                    "damped_period_s", "first_period_s", "number_of_oscillations",
                    "number_of_swings", "log_decrement", "damping_ratio",
                    "peak_flexion_velocity_deg_s", "peak_extension_velocity_deg_s")
#: Torque terms of ``peak_torques`` (the optional ones only when the scenario has them).
TORQUE_TERMS = ("passive", "gravity", "active", "coupled", "muscle", "net")

_TOP_KEYS = ("base", "description", "set", "seed", "samples", "sample", "grid", "output")
_OUTPUT_KEYS = ("chunk_size", "metrics", "sample_interval_s", "settle_velocity_deg_s",
                "settle_time_s")
_DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # name: (required keys, optional keys) besides "dist"
    "normal": (("mean", "sd"), ("min", "max")),
    "uniform": (("low", "high"), ()),
    "loguniform": (("low", "high"), ()),
    "choice": (("values",), ("weights",)),
}
_FORBIDDEN = {"model": "the model fixes the joints and the metrics: sweep one model per spec",
              "simulation.save_every": "set by [output] sample_interval_s",
              "simulation.settle": "every run of a sweep goes to its end; settle_time_s is a "
                                   "metric ([output] settle_velocity_deg_s, settle_time_s)"}
_PASSIVE_FIELDS = ("c", "k1", "k2", "k3", "k4", "phi1_deg", "phi2_deg")
_ACTIVE_FIELDS = {"kp": "kp", "kd": "kd", "offset_deg": "offset", "amplitude_deg": "amplitude",
                  "frequency_hz": "omega", "phase_deg": "phase", "torque_limit_n_m": "limit"}
_BATCH_MODELS = ("arm", "leg", "knee")


# --------------------------------------------------------------------------------------------
# Progress bar
# --------------------------------------------------------------------------------------------
class Progress:
    """A text progress bar on stderr with rate and ETA (no dependency).

    On a terminal the bar is redrawn in place (at most every 0.2 s); elsewhere (a log file, CI)
    one line is printed at most every 10 s and at the end. ``already`` counts work done before
    this session (a resumed sweep): it fills the bar but not the rate.
    """

    def __init__(self, total: int, label: str, *, unit: str = "runs", already: int = 0,
                 stream: IO[str] | None = None, enabled: bool = True) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.unit = unit
        self.done = int(already)
        self.already = int(already)
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.perf_counter()
        self._last = -math.inf
        self.note = ""

    def update(self, n: int = 0, note: str | None = None) -> None:
        """Advance by ``n`` and redraw (throttled)."""
        self.done = min(self.total, self.done + int(n))
        if note is not None:
            self.note = note
        now = time.perf_counter()
        if now - self._last >= (0.2 if self.tty else 10.0) or self.done >= self.total:
            self._last = now
            self._draw(now)

    def line(self, now: float | None = None) -> str:
        """The current bar as text."""
        now = time.perf_counter() if now is None else now
        frac = self.done / self.total
        width = 24
        filled = int(round(frac * width))
        elapsed = now - self.start
        new = self.done - self.already
        rate = new / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        text = (f"{self.label} [{'#' * filled}{'.' * (width - filled)}] {100 * frac:3.0f}% "
                f"{self.done}/{self.total} {self.unit}, {rate:,.0f} {self.unit}/s, "
                f"elapsed {_duration(elapsed)}, ETA {_duration(eta)}")
        return text + (f" {self.note}" if self.note else "")

    def _draw(self, now: float) -> None:
        if not self.enabled:
            return
        self._drawn = (self.done, self.note)
        if self.tty:
            self.stream.write("\r" + self.line(now) + "\x1b[K")
        else:
            self.stream.write(self.line(now) + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Draw the final state and end the line."""
        if self.enabled:
            if getattr(self, "_drawn", None) != (self.done, self.note):
                self._draw(time.perf_counter())
            if self.tty:
                self.stream.write("\n")
                self.stream.flush()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60):02d} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"


# --------------------------------------------------------------------------------------------
# Distributions
# --------------------------------------------------------------------------------------------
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


def _native(value: Any) -> Any:
    """A numpy scalar as the Python scalar a scenario expects."""
    return value.item() if isinstance(value, np.generic) else value


# --------------------------------------------------------------------------------------------
# The plan: a parsed, checked spec
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepPlan:
    """A checked sweep: the base scenario, the swept keys, the output settings.

    Build one with :func:`load_spec`. It is small and picklable (the cluster's tasks take it).

    Attributes
    ----------
    base
        The base scenario as a validated dict (``set`` overrides applied).
    base_name
        The spec's ``base`` as given.
    seed, samples
        The random draws' seed and their number (0: no draws).
    sample
        The drawn keys' distributions, in spec order.
    grid
        (key, values) pairs, in spec order (the last key varies fastest).
    chunk_size, metrics, sample_interval_s, settle_velocity_deg_s, settle_time_s
        ``[output]``.
    spec
        The spec as parsed (echoed into ``sweep.json``).
    """

    base: Mapping[str, Any]
    base_name: str
    seed: int
    samples: int
    sample: tuple[Distribution, ...]
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    chunk_size: int
    metrics: tuple[str, ...]
    sample_interval_s: float
    settle_velocity_deg_s: float
    settle_time_s: float
    spec: Mapping[str, Any] = field(default_factory=dict)

    # -- runs ------------------------------------------------------------------------------
    @property
    def grid_points(self) -> int:
        """Number of grid combinations (1 without a grid)."""
        return int(np.prod([len(v) for _, v in self.grid], dtype=np.int64)) if self.grid else 1

    @property
    def n_runs(self) -> int:
        """Number of runs: grid points x samples."""
        return self.grid_points * max(self.samples, 1)

    @property
    def n_chunks(self) -> int:
        """Number of Parquet chunks."""
        return -(-self.n_runs // self.chunk_size)

    @property
    def keys(self) -> tuple[str, ...]:
        """Swept keys: grid keys then drawn keys, in spec order."""
        return tuple(k for k, _ in self.grid) + tuple(d.key for d in self.sample)

    def chunk_range(self, index: int) -> tuple[int, int]:
        """Runs ``lo .. hi - 1`` of chunk ``index``."""
        if not 0 <= index < self.n_chunks:
            raise IndexError(f"chunk {index} of {self.n_chunks}")
        lo = index * self.chunk_size
        return lo, min(self.n_runs, lo + self.chunk_size)

    def parameters(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """The swept keys' values for runs ``lo .. hi - 1``."""
        runs = np.arange(lo, hi, dtype=np.int64)
        samples = max(self.samples, 1)
        g, s = runs // samples, runs % samples
        out: dict[str, np.ndarray] = {}
        if self.grid:
            shape = tuple(len(v) for _, v in self.grid)
            idx = np.unravel_index(g, shape)
            for (key, values), i in zip(self.grid, idx, strict=True):
                out[key] = _column_array(list(values))[i]
        if self.sample:
            # draws are contiguous in s except where the grid index changes: draw each stretch
            starts = np.flatnonzero(np.diff(s, prepend=-2) != 1)
            ends = np.append(starts[1:], len(s))
            for d in self.sample:
                parts = [d.draw(self.seed, int(s[a]), int(s[a]) + (b - a))
                         for a, b in zip(starts, ends, strict=True)]
                out[d.key] = np.concatenate(parts) if parts else np.empty(0)
        return out

    # -- model facts -------------------------------------------------------------------------
    @property
    def joints(self) -> tuple[str, ...]:
        """Joints of the base model."""
        from limbsim.model.scenario import MODEL_JOINTS

        return MODEL_JOINTS[str(self.base["model"])]

    @property
    def pendulum_applies(self) -> bool:
        """The seated knee without a muscle (the pendulum test)."""
        return self.base["model"] == "knee" and "muscle" not in self.base and not any(
            k.startswith("muscle") for k in self.keys)

    @property
    def torque_terms(self) -> dict[str, tuple[str, ...]]:
        """Torque terms reported per joint under ``peak_torques``."""
        out = {}
        for j in self.joints:
            terms = ["passive", "gravity"]
            table = self.base.get("joints", {}).get(j, {})
            if "active" in table or any(k.startswith(f"joints.{j}.active") for k in self.keys):
                terms.append("active")
            if "coupled_passive" in self.base or any(k.startswith("coupled_passive")
                                                     for k in self.keys):
                terms.append("coupled")
            muscle = self.base.get("muscle")
            if muscle is not None and muscle.get("joint", "knee") == j:
                terms.append("muscle")
            terms.append("net")
            out[j] = tuple(terms)
        return out

    def metric_columns(self) -> tuple[str, ...]:
        """Names of the metric columns, in order."""
        cols: list[str] = []
        if "final_state" in self.metrics:
            for j in self.joints:
                cols += [f"final_{j}_deg", f"final_{j}_vel_deg_s"]
        if "pendulum" in self.metrics:
            cols += [f"pendulum_{m}" for m in PENDULUM_COLUMNS]
        if "peak_torques" in self.metrics:
            for j, terms in self.torque_terms.items():
                cols += [f"peak_{j}_{term}_torque_n_m" for term in terms]
        if "settle_time" in self.metrics:
            cols.append("settle_time_s")
        return tuple(cols)

    def schema(self) -> Any:
        """The Parquet schema of every chunk (a :class:`pyarrow.Schema`)."""
        import pyarrow as pa

        fields = [pa.field("run", pa.int64())]
        for key, arr in self.parameters(0, 1).items():
            kind = arr.dtype.kind
            typ = {"b": pa.bool_(), "i": pa.int64(), "f": pa.float64()}.get(kind, pa.string())
            fields.append(pa.field(key, typ))
        fields.append(pa.field("status", pa.string()))
        fields += [pa.field(c, pa.float64()) for c in self.metric_columns()]
        return pa.schema(fields)

    @property
    def digest(self) -> str:
        """SHA-256 of everything that determines the rows (not the description)."""
        payload = {"base": self.base, "seed": self.seed, "samples": self.samples,
                   "sample": [(d.key, d.dist, dict(d.params)) for d in self.sample],
                   "grid": [(k, list(v)) for k, v in self.grid], "chunk_size": self.chunk_size,
                   "metrics": list(self.metrics), "sample_interval_s": self.sample_interval_s,
                   "settle_velocity_deg_s": self.settle_velocity_deg_s,
                   "settle_time_s": self.settle_time_s}
        text = json.dumps(payload, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def describe(self) -> list[str]:
        """How the sweep will run: runs, chunks, and the path each swept key takes."""
        lines = []
        size = (f"{self.grid_points} grid points x {self.samples} draws" if self.grid and self.samples
                else f"{self.grid_points} grid points" if self.grid else f"{self.samples} draws")
        lines.append(f"{self.n_runs:,} runs ({size}) of {self.base_name} in {self.n_chunks} "
                     f"chunk(s) of up to {self.chunk_size:,} runs")
        sim = self.base.get("simulation", {})
        integrators = {sim.get("integrator", "rk4")}
        for key, values in self.grid:
            if key == "simulation.integrator":
                integrators |= set(values)
        batchable = self.base["model"] in _BATCH_MODELS
        from limbsim.sim.solvers import FIXED_STEP

        per_variant = [k for k in self.keys if _batch_field(k, self.joints) is not None]
        grouped = [k for k in self.keys if _batch_field(k, self.joints) is None]
        if batchable and integrators <= set(FIXED_STEP):
            if per_variant:
                lines.append("varied per variant inside the batch kernel: " + ", ".join(per_variant))
            if grouped:
                lines.append("change the model itself, so each distinct value is its own batch "
                             "call: " + ", ".join(grouped))
                drawn = [d.key for d in self.sample if d.key in grouped and d.dist != "choice"]
                if drawn:
                    lines.append(f"note: {', '.join(drawn)} is drawn from a continuous "
                                 "distribution, so every run is its own batch call (one run at "
                                 "a time, one core); use a grid or a choice for many runs")
        else:
            why = ("the knee-spherical model" if not batchable
                   else "the adaptive integrator(s) " + ", ".join(sorted(integrators - set(FIXED_STEP))))
            lines.append(f"note: {why} has no batch path: those runs go one at a time through "
                         "limbsim.sim.simulation.run (one core; much slower)")
        lines.append("metrics: " + ", ".join(self.metrics) + f" (from trajectories kept every "
                     f"{self.sample_interval_s:g} s)")
        return lines


def _batch_field(key: str, joints: Sequence[str]) -> tuple[str, ...] | None:
    """How ``key`` enters :meth:`Batch.run`, or None if it changes the model itself."""
    if key in ("subject.mass_kg", "subject.height_m"):
        return ("subject", key.split(".")[1])
    parts = key.split(".")
    if len(parts) == 2 and parts[0] == "initial":
        for j in joints:
            if parts[1] == f"{j}_deg":
                return ("initial_deg", j)
            if parts[1] == f"{j}_vel_deg_s":
                return ("initial_vel", j)
    if len(parts) == 4 and parts[0] == "joints" and parts[1] in joints:
        if parts[2] == "passive" and parts[3] in _PASSIVE_FIELDS:
            return ("passive", parts[1], parts[3])
        if parts[2] == "active" and parts[3] in _ACTIVE_FIELDS:
            return ("active", parts[1], parts[3])
    return None


# --------------------------------------------------------------------------------------------
# Parsing and checking the spec
# --------------------------------------------------------------------------------------------
def load_spec(spec: str | os.PathLike[str] | Mapping[str, Any], *,
              base_dir: str | os.PathLike[str] | None = None) -> SweepPlan:
    """Parse and check a sweep spec (a TOML path or a parsed mapping); see the module docstring.

    Parameters
    ----------
    spec
        A ``.toml`` path or the parsed spec.
    base_dir
        Where a relative ``base`` path is looked up (default: the spec file's folder, or the
        working directory for a mapping).

    Raises
    ------
    InputError
        For any malformed key or value, naming the key, before any run.
    """
    if isinstance(spec, Mapping):
        data = dict(spec)
        folder = Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        path = Path(spec)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError("spec", str(path), "a readable UTF-8 TOML file", str(exc)) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError("spec", str(path), "a valid TOML file", str(exc)) from None
        folder = Path(base_dir) if base_dir is not None else path.parent
    for key in data:
        if key not in _TOP_KEYS:
            raise InputError(key, data[key], "the keys " + ", ".join(_TOP_KEYS),
                             _close(key, _TOP_KEYS) or "unknown key")

    base, base_name = _load_base(data, folder)
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise InputError("seed", seed, "an integer >= 0")
    sample_tables = _flatten(data.get("sample", {}), "sample", leaf=_is_distribution)
    samples = data.get("samples")
    if samples is None:
        if sample_tables:
            raise InputError("samples", None, "an integer >= 1 (the number of draws)",
                             "required with [sample] tables")
        samples = 0
    elif not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise InputError("samples", samples, "an integer >= 1")
    elif not sample_tables:
        raise InputError("samples", samples, "a count of draws of the [sample.<key>] tables",
                         'add e.g. [sample."subject.mass_kg"] with dist = "normal", ...')
    dists = tuple(_distribution(key, table) for key, table in sample_tables.items())

    grid_lists = _flatten(data.get("grid", {}), "grid", leaf=lambda v: not isinstance(v, Mapping))
    grid = []
    for key, values in grid_lists.items():
        where = f"grid.{key}"
        if not isinstance(values, list):
            raise InputError(where, values, "a list of values, e.g. [0.2, 0.4, 0.8]")
        if not values:
            raise InputError(where, values, "a non-empty list of values")
        if any(isinstance(v, list | dict) for v in values):
            raise InputError(where, values, "a list of numbers, strings or booleans")
        kinds = {_kind(v) for v in values}
        if len(kinds) > 1:
            raise InputError(where, values, "values of one type (all numbers, all strings or "
                             "all booleans)")
        if key in sample_tables:
            raise InputError(where, values, "a key that is not also drawn in [sample]")
        grid.append((key, tuple(values)))
    if not grid and not dists:
        raise InputError("grid", data.get("grid"), "a non-empty [grid] and/or samples with "
                         "[sample.<key>] tables", "a sweep needs something to vary")

    out = data.get("output", {})
    if not isinstance(out, Mapping):
        raise InputError("output", out, "a table")
    for key in out:
        if key not in _OUTPUT_KEYS:
            raise InputError(f"output.{key}", out[key], "the keys " + ", ".join(_OUTPUT_KEYS),
                             _close(key, _OUTPUT_KEYS) or "unknown key")
    chunk = out.get("chunk_size", DEFAULT_CHUNK_SIZE)
    if not isinstance(chunk, int) or isinstance(chunk, bool) or not 1 <= chunk <= MAX_CHUNK_SIZE:
        raise InputError("output.chunk_size", chunk, f"an integer from 1 to {MAX_CHUNK_SIZE:,}")
    sim = base.get("simulation", {})
    interval = _positive(out, "sample_interval_s", DEFAULT_SAMPLE_INTERVAL_S)
    settle_v = _positive(out, "settle_velocity_deg_s", float(sim.get("settle_velocity_deg_s", 0.5)))
    settle_t = _positive(out, "settle_time_s", float(sim.get("settle_time_s", 0.5)))

    plan = SweepPlan(base=base, base_name=base_name, seed=seed, samples=samples, sample=dists,
                     grid=tuple(grid), chunk_size=chunk, metrics=(), sample_interval_s=interval,
                     settle_velocity_deg_s=settle_v, settle_time_s=settle_t, spec=data)
    applicable = ["final_state", "settle_time"]
    if plan.pendulum_applies:
        applicable.insert(1, "pendulum")
    if base["model"] != "knee-spherical":
        applicable.insert(-1, "peak_torques")
    metrics = out.get("metrics", applicable)
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise InputError("output.metrics", metrics, "a non-empty list of " + ", ".join(METRICS))
    for m in metrics:
        if m not in METRICS:
            raise InputError("output.metrics", m, ", ".join(METRICS), _close(m, METRICS))
        if m not in applicable:
            raise InputError("output.metrics", m, "metrics that apply to this sweep: "
                             + ", ".join(applicable),
                             "the pendulum metrics need the seated knee model without a muscle"
                             if m == "pendulum" else "the knee-spherical model has no joint torques")
    if len(set(metrics)) != len(metrics):
        raise InputError("output.metrics", metrics, "each metric group once")
    plan = dataclasses.replace(plan, metrics=tuple(m for m in METRICS if m in metrics))
    _check_values(plan)
    return plan


def _close(word: str, choices: Sequence[str]) -> str | None:
    import difflib

    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f"unknown key; did you mean {close[0]}?" if close else None


def _kind(v: Any) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int | float):
        return "number"
    return type(v).__name__


def _positive(table: Mapping[str, Any], key: str, default: float) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and value > 0):
        raise InputError(f"output.{key}", value, "a positive number")
    return float(value)


def _load_base(data: Mapping[str, Any], folder: Path) -> tuple[dict[str, Any], str]:
    """The base scenario as a validated dict, with the spec's ``set`` overrides."""
    from limbsim.model.scenario import builtin_scenarios, load_scenario, scenario_to_dict

    name = data.get("base")
    if not isinstance(name, str) or not name:
        raise InputError("base", name, "a built-in scenario name or a scenario TOML path",
                         "required")
    overrides = data.get("set", [])
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise InputError("set", overrides, 'a list of "key=value" strings, e.g. '
                         '["simulation.duration_s=5"]')
    source: str | Path = name
    if name not in builtin_scenarios():
        source = Path(name) if Path(name).is_absolute() else folder / name
    sc = load_scenario(source, overrides)
    return scenario_to_dict(sc), name


def _is_distribution(v: Any) -> bool:
    """A ``[sample.<key>]`` table: a table with ``dist`` or with any non-table value."""
    return isinstance(v, Mapping) and ("dist" in v or not all(isinstance(x, Mapping)
                                                              for x in v.values()))


def _flatten(table: Any, where: str, *, leaf: Callable[[Any], bool]) -> dict[str, Any]:
    """A table of dotted keys, nested TOML tables joined with dots down to the leaves."""
    if not isinstance(table, Mapping):
        raise InputError(where, table, "a table")
    out: dict[str, Any] = {}

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for k, v in node.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if leaf(v):
                out[key] = v
            elif isinstance(v, Mapping):
                walk(v, key)
            else:
                raise InputError(f"{where}.{key}", v, 'a table with dist = "normal", "uniform", '
                                 '"loguniform" or "choice"' if where == "sample" else "a list")
    walk(table, "")
    return out


def _number(table: Mapping[str, Any], key: str, where: str) -> float:
    v = table.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{where}.{key}", v, "a finite number")
    return float(v)


def _distribution(key: str, table: Mapping[str, Any]) -> Distribution:
    """Check one ``[sample.<key>]`` table."""
    where = f"sample.{key}"
    dist = table.get("dist")
    if dist not in _DISTRIBUTIONS:
        raise InputError(f"{where}.dist", dist, ", ".join(_DISTRIBUTIONS),
                         _close(str(dist), tuple(_DISTRIBUTIONS)))
    required, optional = _DISTRIBUTIONS[dist]
    for k in table:
        if k != "dist" and k not in required + optional:
            raise InputError(f"{where}.{k}", table[k], f"the keys of {dist}: "
                             + ", ".join(("dist",) + required + optional), "unknown key")
    for k in required:
        if k not in table:
            raise InputError(f"{where}.{k}", None, f"a value (required by {dist})")
    params = {k: table[k] for k in required + optional if k in table}
    if dist == "normal":
        mean, sd = _number(table, "mean", where), _number(table, "sd", where)
        if sd <= 0:
            raise InputError(f"{where}.sd", sd, "> 0")
        lo = _number(table, "min", where) if "min" in table else -math.inf
        hi = _number(table, "max", where) if "max" in table else math.inf
        if not lo < hi:
            raise InputError(f"{where}.max", hi, f"greater than min = {lo:g}")
        from scipy.special import ndtr

        if ndtr((hi - mean) / sd) - ndtr((lo - mean) / sd) < 1e-12:
            raise InputError(f"{where}.min", lo, f"a range [min, max] that holds some of the "
                             f"normal's mass (mean {mean:g}, sd {sd:g})")
    elif dist in ("uniform", "loguniform"):
        low, high = _number(table, "low", where), _number(table, "high", where)
        if not low < high:
            raise InputError(f"{where}.high", high, f"greater than low = {low:g}")
        if dist == "loguniform" and low <= 0:
            raise InputError(f"{where}.low", low, "> 0 for loguniform")
    else:
        values = table["values"]
        if not isinstance(values, list) or not values or any(isinstance(v, list | dict)
                                                             for v in values):
            raise InputError(f"{where}.values", values, "a non-empty list of numbers, strings "
                             "or booleans")
        if len({_kind(v) for v in values}) > 1:
            raise InputError(f"{where}.values", values, "values of one type")
        if "weights" in table:
            w = table["weights"]
            if (not isinstance(w, list) or len(w) != len(values)
                    or not all(isinstance(x, int | float) and not isinstance(x, bool)
                               and math.isfinite(x) and x >= 0 for x in w) or sum(w) <= 0):
                raise InputError(f"{where}.weights", w, f"{len(values)} numbers >= 0, not all 0")
    return Distribution(key, str(dist), params)


def _set_values(base: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of the scenario dict ``base`` with dotted keys set (tables created)."""
    out = copy.deepcopy(dict(base))
    for key, value in values.items():
        node = out
        parts = key.split(".")
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {}
            elif not isinstance(nxt, dict):
                raise InputError(key, value, f"a key inside a table; {'.'.join(parts[:i + 1])} "
                                 "is a value, not a table")
            node = nxt
        if isinstance(node.get(parts[-1]), dict):
            raise InputError(key, value, f"a value for a key; {key} is a table")
        node[parts[-1]] = _native(value)
    return out


def _check_values(plan: SweepPlan) -> None:
    """Every value each swept key takes, validated in the base scenario (before any run)."""
    from limbsim.model.scenario import scenario_from_dict

    def check(where: str, key: str, value: Any) -> None:
        try:
            scenario_from_dict(_set_values(plan.base, {key: value}))
        except InputError as exc:
            allowed = exc.allowed if exc.field == key else f"({exc.field}: {exc.allowed})"
            raise InputError(f"{where}.{key}", _native(value), allowed, exc.hint) from None

    for key in plan.keys:
        for prefix, why in _FORBIDDEN.items():
            if key == prefix:
                where = "grid" if key in dict(plan.grid) else "sample"
                raise InputError(f"{where}.{key}", None, "a key other than model, "
                                 "simulation.save_every and simulation.settle", why)
    for key, values in plan.grid:
        for v in values:
            check("grid", key, v)
    for d in plan.sample:
        if d.dist == "choice":
            for v in d.params["values"]:
                check("sample", d.key, v)
            continue
        lo, hi = math.inf, -math.inf
        block = 1_000_000
        for a in range(0, plan.samples, block):
            x = d.draw(plan.seed, a, min(plan.samples, a + block))
            lo, hi = min(lo, float(x.min())), max(hi, float(x.max()))
        for v in (lo, hi):
            try:
                check("sample", d.key, v)
            except InputError as exc:
                raise InputError(exc.field, v, exc.allowed,
                                 (exc.hint + "; " if exc.hint else "") + "a draw of this "
                                 "distribution; bound it (normal: min, max)") from None


# --------------------------------------------------------------------------------------------
# Trajectories of a group of runs (one model), batched or one at a time
# --------------------------------------------------------------------------------------------
@dataclass
class Trajectories:
    """Saved trajectories of G runs of one model, the input of the metrics.

    Attributes
    ----------
    t
        (S,) saved times, s.
    q_deg, qd_deg_s
        (G, S, n) clinical joint angles (deg) and velocities (deg/s); a run that stopped early
        repeats its last state.
    torques
        Term name -> (G, S, n) joint torques, N m: the terms of :data:`TORQUE_TERMS` but
        ``net`` that the model has (a missing term is zero).
    status
        (G,) status names.
    joints
        Joint names.
    """

    t: np.ndarray
    q_deg: np.ndarray
    qd_deg_s: np.ndarray
    torques: dict[str, np.ndarray]
    status: np.ndarray
    joints: tuple[str, ...]


def _batch_trajectories(sc: Any, params: Mapping[str, np.ndarray], rows: np.ndarray,
                        threads: int | None) -> Iterator[tuple[np.ndarray, Trajectories]]:
    """Run the rows of one model through :class:`Batch`, in memory-bounded sub-batches."""
    from limbsim.model.scenario import resolved_passive
    from limbsim.physics.model import joint_column
    from limbsim.physics.terms.passive import RAD2DEG
    from limbsim.sim.batch import Batch, batch_torques

    b = Batch.from_scenario(sc)
    chain = b.chain
    joints, n = chain.joints, chain.n
    sim = sc.simulation
    every = int(sim.save_every)
    nsteps = int(round(sim.duration_s / sim.dt_s))
    samples = nsteps // every + 1 + (1 if nsteps % every else 0)
    per_run = samples * (b.layout.size + 12 * n) * 8
    sub = max(1, min(len(rows), MEMORY_BUDGET_BYTES // per_run))
    passive_sets = resolved_passive(sc)
    fields = {key: _batch_field(key, joints) for key in params}
    for start in range(0, len(rows), sub):
        r = rows[start:start + sub]
        G = len(r)
        kw: dict[str, Any] = {"initial_deg": {}, "initial_vel_deg_s": {}, "passive": {},
                              "active": {}}
        J = np.repeat(b.km.joints[None], G, axis=0)
        mass = np.full(G, chain.subject.mass_kg)
        height = np.full(G, chain.subject.height_m)
        for key, spec in fields.items():
            if spec is None:
                continue
            v = np.asarray(params[key][r], dtype=np.float64)
            if spec[0] == "subject":
                if spec[1] == "mass_kg":
                    mass = v
                else:
                    height = v
            elif spec[0] == "initial_deg":
                kw["initial_deg"][spec[1]] = v
            elif spec[0] == "initial_vel":
                kw["initial_vel_deg_s"][spec[1]] = v
            elif spec[0] == "passive":
                j, name = joints.index(spec[1]), spec[2]
                p = passive_sets[spec[1]]
                deg_exponent = p is not None and p.exponent_unit == "deg"
                if name in ("phi1_deg", "phi2_deg"):
                    v, field_name = np.radians(v), name[:4]
                else:
                    field_name = name
                    if name in ("k2", "k4") and deg_exponent:
                        v = v * RAD2DEG
                J[:, j, joint_column("passive", field_name)] = v
                kw["passive"][(spec[1], field_name)] = v
            else:
                j, name = joints.index(spec[1]), _ACTIVE_FIELDS[spec[2]]
                if spec[2] in ("offset_deg", "amplitude_deg", "phase_deg"):
                    v = np.radians(v)
                elif spec[2] == "frequency_hz":
                    v = 2.0 * math.pi * v
                J[:, j, joint_column("active", name)] = v
                kw["active"][(spec[1], name)] = v
        res = b.run(G, mass_kg=mass, height_m=height, solver=sim.integrator, dt=sim.dt_s,
                    duration=sim.duration_s, keep="every", save_every=every,
                    energy_check=sim.energy_check, workers=threads, **kw)
        t_saved, status = res.t, res.status
        fa = (mass / chain.subject.mass_kg) * (height / chain.subject.height_m) ** 2
        fg = (mass / chain.subject.mass_kg) * (height / chain.subject.height_m)
        q, qd = res.layout.joint_state(res.sigma, res.base_rad, res.states)
        torques = batch_torques(b.km, res.t, res.states, fa, fg, J)
        np.degrees(q, out=q)
        np.degrees(qd, out=qd)
        del res
        yield r, Trajectories(t=t_saved, q_deg=q, qd_deg_s=qd, torques=torques,
                              status=status, joints=joints)


#: Runs of the one-at-a-time path held in memory at once (each keeps all its signals).
SINGLE_BLOCK = 64


def _single_trajectories(sc_dict: Mapping[str, Any], params: Mapping[str, np.ndarray],
                         rows: np.ndarray) -> Iterator[tuple[np.ndarray, Trajectories]]:
    """Run each row through :func:`limbsim.sim.simulation.run` (models without a batch path), in
    blocks of :data:`SINGLE_BLOCK` runs."""
    from limbsim.model.scenario import MODEL_JOINTS, scenario_from_dict
    from limbsim.sim.simulation import run

    joints = MODEL_JOINTS[str(sc_dict["model"])]
    terms = {"passive": ("passive_elastic", "passive_damping"), "gravity": ("gravity",),
             "active": ("active",), "coupled": ("coupled_passive",), "muscle": ("muscle",)}
    for start in range(0, len(rows), SINGLE_BLOCK):
        block = rows[start:start + SINGLE_BLOCK]
        results: list[Any] = []
        for row in block:
            try:
                sc = scenario_from_dict(_set_values(sc_dict, {k: v[row] for k, v in params.items()}))
                results.append(run(sc, raise_on_divergence=False))
            except InputError:
                results.append(None)
        good = [res for res in results if res is not None]
        t = max((res.t for res in good), key=len) if good else np.zeros(1)
        S, n, G = len(t), len(joints), len(block)
        q = np.full((G, S, n), np.nan)
        qd = np.full((G, S, n), np.nan)
        present = {term for res in good for term, parts in terms.items() for j in joints
                   for part in parts if f"{j}_{part}_torque_n_m" in res.columns}
        torques = {term: np.zeros((G, S, n)) for term in terms if term in present}
        status = np.empty(G, dtype=object)
        for g, res in enumerate(results):
            if res is None:
                status[g] = "invalid"
                continue
            status[g] = res.status
            for j, name in enumerate(joints):
                for arr, col in ((q, f"{name}_deg"), (qd, f"{name}_vel_deg_s")):
                    arr[g, :, j] = _pad(res[col], S)
                for term, parts in terms.items():
                    for part in parts if term in torques else ():
                        col = f"{name}_{part}_torque_n_m"
                        if col in res.columns:
                            torques[term][g, :, j] += _pad(res[col], S)
        yield block, Trajectories(t=t, q_deg=q, qd_deg_s=qd, torques=torques,
                                  status=status.astype(str), joints=joints)


def _pad(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` to length n, repeating its last value."""
    return x[:n] if len(x) >= n else np.concatenate([x, np.full(n - len(x), x[-1])])


# --------------------------------------------------------------------------------------------
# Vectorized metrics
# --------------------------------------------------------------------------------------------
def settle_times(t: np.ndarray, qd_deg_s: np.ndarray, threshold_deg_s: float,
                 hold_s: float) -> np.ndarray:
    """Settle time of each run: the first saved time after which every |joint speed| stays
    below ``threshold_deg_s`` to the end, if at least ``hold_s`` of the run remains; else NaN.

    ``qd_deg_s`` is (G, S, n) or (G, S). The resolution is the saving interval; with a
    decaying motion this is the start of the quiet window of the kernel's settle detection
    (:func:`limbsim.physics.kernels.integrate_fixed`).
    """
    v = np.abs(qd_deg_s)
    moving = (v >= threshold_deg_s).any(axis=2) if v.ndim == 3 else v >= threshold_deg_s
    S = moving.shape[1]
    any_moving = moving.any(axis=1)
    last = S - 1 - np.argmax(moving[:, ::-1], axis=1)
    first_quiet = np.where(any_moving, last + 1, 0)
    out = np.full(moving.shape[0], np.nan)
    ok = first_quiet < S
    ts = t[np.minimum(first_quiet, S - 1)]
    ok &= (t[-1] - ts) >= hold_s - 1e-12
    out[ok] = ts[ok]
    return out


def _compact(rows: np.ndarray, values: np.ndarray, n_rows: int, k: int) -> np.ndarray:
    """(n_rows, k) array holding, per row, the first k ``values`` of that row (NaN after).
    ``rows`` must be sorted."""
    out = np.full((n_rows, k), np.nan)
    if rows.size:
        first = np.searchsorted(rows, np.arange(n_rows))
        rank = np.arange(rows.size) - first[rows]
        keep = rank < k
        out[rows[keep], rank[keep]] = values[keep]
    return out


def _first_after(times: np.ndarray, values: np.ndarray, after: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the first (value, time) with time > ``after`` (NaN if none or after is NaN)."""
    with np.errstate(invalid="ignore"):
        later = times > after[:, None]
    has = later.any(axis=1)
    i = np.argmax(later, axis=1)
    r = np.arange(times.shape[0])
    return (np.where(has, values[r, i], np.nan), np.where(has, times[r, i], np.nan))


def pendulum_metrics_batch(t: np.ndarray, knee_deg: np.ndarray, knee_vel_deg_s: np.ndarray, *,
                           min_peak_prominence_deg: float = MIN_PEAK_PROMINENCE_DEG,
                           max_peaks: int = MAX_PEAKS) -> dict[str, np.ndarray]:
    """Pendulum-test metrics of N noise-free simulated traces at once, with numpy only.

    The definitions are those of :func:`limbsim.analysis.pendulum.pendulum_metrics` (Whelan et al. 2018,
    doi:10.1186/s12984-018-0411-x; Martino et al. 2020, Front Hum Neurosci 14:602595), computed
    from the model's exact angular velocity instead of peak finding with scipy:

    - turning points are the sign changes of the velocity; each is the larger (maximum) or
      smaller (minimum) of the two samples around the change, refined to sub-sample accuracy by
      the parabola through it and its neighbours, exactly as the scalar analysis refines peaks
      (times then are ``t_i + offset dt``, dt = t[1] - t[0]); turning points on the first or
      last sample are not peaks (the release at rest is not an extension peak);
    - a turning point counts as a peak if its prominence, approximated by the smaller of its
      swings to the neighbouring turning points (the trace's first sample on the left of the
      first, the extreme of the rest of the trace on the right of the last), is at least
      ``min_peak_prominence_deg``: for a monotonically decaying oscillation this is the
      prominence of :func:`scipy.signal.find_peaks`;
    - rest q_r = mean of the samples in the last 10 % of the duration; start q_0 = first sample;
    - released from extension (q_0 <= q_r): F1 = first flexion peak, E1 = first extension peak
      after F1, F1amp = F1 - q_0; from a flexed start: E1 = first extension peak, F1 = the first
      flexion peak after it, F1amp = |E1 - q_0|;
    - Plat = |q_0 - q_r|, RI = F1amp / Plat; T_d = median of the intervals between successive
      flexion peaks and between successive extension peaks, pooled (twice the half period
      when there is one peak of each kind); first_period_s = F2 - F1 time;
    - log decrement delta = -slope of ln a_i against i, weighted by a_i^2, over the leading run
      of positive flexion amplitudes a_i = F_i - q_r from F1 on; zeta = delta / sqrt(4 pi^2 +
      delta^2);
    - peak flexion / extension velocity = max / min of the saved velocity.

    Parameters
    ----------
    t
        (S,) uniformly spaced times, s, from the release.
    knee_deg, knee_vel_deg_s
        (N, S) knee angle (deg, flexion positive) and its exact velocity (deg/s).

    Returns
    -------
    dict
        The names of :data:`PENDULUM_COLUMNS` -> (N,) float arrays (NaN where undefined).
    """
    y = np.asarray(knee_deg, dtype=np.float64)
    v = np.asarray(knee_vel_deg_s, dtype=np.float64)
    N, S = y.shape
    dt = float(t[1] - t[0])
    start = y[:, 0]
    tail = t >= t[-1] - 0.10 * (t[-1] - t[0])
    rest = y[:, tail].mean(axis=1)

    pos = v > 0.0
    rows, cols = np.nonzero(pos[:, :-1] != pos[:, 1:])
    k = cols + 1
    is_max = pos[rows, cols]
    ya, yb = y[rows, k - 1], y[rows, k]
    i = np.where(is_max, np.where(yb > ya, k, k - 1), np.where(yb < ya, k, k - 1))
    inner = (i > 0) & (i < S - 1)
    rows, i, is_max = rows[inner], i[inner], is_max[inner]
    ym, y0, yp = y[rows, i - 1], y[rows, i], y[rows, i + 1]
    curv = ym - 2.0 * y0 + yp
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(curv != 0.0, np.clip(0.5 * (ym - yp) / curv, -0.5, 0.5), 0.0)
    value = y0 - 0.25 * (ym - yp) * off
    when = t[i] + off * dt

    # prominence ~ the smaller swing to the neighbouring turning points
    same_prev = np.concatenate([[False], rows[1:] == rows[:-1]])
    same_next = np.concatenate([rows[:-1] == rows[1:], [False]])
    prev_val = np.where(same_prev, np.roll(value, 1), start[rows])
    if rows.size:
        suffix_min = np.minimum.accumulate(y[:, ::-1], axis=1)[:, ::-1]
        suffix_max = np.maximum.accumulate(y[:, ::-1], axis=1)[:, ::-1]
        end_val = np.where(is_max, suffix_min[rows, i], suffix_max[rows, i])
    else:
        end_val = value
    next_val = np.where(same_next, np.roll(value, -1), end_val)
    prom = np.minimum(np.abs(value - prev_val), np.abs(value - next_val))
    counted = prom >= min_peak_prominence_deg

    sel_max = counted & is_max
    sel_min = counted & ~is_max
    n_max = np.bincount(rows[sel_max], minlength=N).astype(float)
    n_min = np.bincount(rows[sel_min], minlength=N).astype(float)
    tmax = _compact(rows[sel_max], when[sel_max], N, max_peaks)
    vmax = _compact(rows[sel_max], value[sel_max], N, max_peaks)
    tmin = _compact(rows[sel_min], when[sel_min], N, max_peaks)
    vmin = _compact(rows[sel_min], value[sel_min], N, max_peaks)

    from_ext = start <= rest
    f1_std, f1t_std = vmax[:, 0], tmax[:, 0]
    e1_std, e1t_std = _first_after(tmin, vmin, f1t_std)
    e1_flx, e1t_flx = vmin[:, 0], tmin[:, 0]
    f1_flx, f1t_flx = _first_after(tmax, vmax, e1t_flx)
    f1 = np.where(from_ext, f1_std, f1_flx)
    f1t = np.where(from_ext, f1t_std, f1t_flx)
    e1 = np.where(from_ext, e1_std, e1_flx)
    e1t = np.where(from_ext, e1t_std, e1t_flx)
    swing = np.where(from_ext, f1, e1)
    f1amp = np.abs(swing - start)
    plateau = np.abs(start - rest)
    with np.errstate(divide="ignore", invalid="ignore"):
        ri = np.where(plateau > 0.0, f1amp / plateau, np.nan)

    pooled = np.concatenate([np.diff(tmax, axis=1), np.diff(tmin, axis=1)], axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: no period
        td = np.nanmedian(pooled, axis=1) if pooled.shape[1] else np.full(N, np.nan)
    one_each = np.isnan(td) & (n_max == 1) & (n_min == 1)
    td = np.where(one_each, 2.0 * np.abs(tmax[:, 0] - tmin[:, 0]), td)

    # log decrement over the leading positive flexion amplitudes from F1 on
    with np.errstate(invalid="ignore"):
        from_f1 = tmax >= f1t[:, None]
        amp = vmax - rest[:, None]
        positive = amp > 0.0
    stop = np.cumsum(from_f1 & ~positive, axis=1) > 0
    use = from_f1 & positive & ~stop
    w = np.where(use, np.where(use, amp, 1.0) ** 2, 0.0)
    la = np.where(use, np.log(np.where(use, amp, 1.0)), 0.0)
    kk = np.arange(max_peaks, dtype=float)[None, :]
    sw = w.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        kbar = (w * kk).sum(axis=1) / sw
        lbar = (w * la).sum(axis=1) / sw
        num = (w * (kk - kbar[:, None]) * (la - lbar[:, None])).sum(axis=1)
        den = (w * (kk - kbar[:, None]) ** 2).sum(axis=1)
        delta = np.where(use.sum(axis=1) >= 2, -num / den, np.nan)
    zeta = delta / np.sqrt(4.0 * math.pi**2 + delta**2)

    return {"start_deg": start, "rest_deg": rest, "first_flexion_peak_deg": f1,
            "first_flexion_peak_time_s": f1t - t[0], "first_extension_peak_deg": e1,
            "first_extension_peak_time_s": e1t - t[0], "first_swing_amplitude_deg": f1amp,
            "plateau_deg": plateau, "relaxation_index": ri, "damped_period_s": td,
            "first_period_s": tmax[:, 1] - tmax[:, 0], "number_of_oscillations": n_max,
            "number_of_swings": n_max + n_min, "log_decrement": delta, "damping_ratio": zeta,
            "peak_flexion_velocity_deg_s": v.max(axis=1),
            "peak_extension_velocity_deg_s": v.min(axis=1)}


def _metrics(plan: SweepPlan, tr: Trajectories) -> dict[str, np.ndarray]:
    """The metric columns of :meth:`SweepPlan.metric_columns` for one group of runs."""
    G = tr.q_deg.shape[0]
    ok = tr.status == "completed"
    out: dict[str, np.ndarray] = {}
    if "final_state" in plan.metrics:
        for j, name in enumerate(tr.joints):
            out[f"final_{name}_deg"] = tr.q_deg[:, -1, j]
            out[f"final_{name}_vel_deg_s"] = tr.qd_deg_s[:, -1, j]
    if "pendulum" in plan.metrics:
        if tr.t.shape[0] >= 3:
            pend = pendulum_metrics_batch(tr.t, tr.q_deg[:, :, 0], tr.qd_deg_s[:, :, 0])
        else:
            pend = {m: np.full(G, np.nan) for m in PENDULUM_COLUMNS}
        for m in PENDULUM_COLUMNS:
            out[f"pendulum_{m}"] = np.where(ok, pend[m], np.nan)
    if "peak_torques" in plan.metrics:
        net = np.zeros_like(tr.q_deg)
        for term_torque in tr.torques.values():
            net += term_torque
        for j, name in enumerate(tr.joints):
            for term in plan.torque_terms[name]:
                x = net if term == "net" else tr.torques.get(term)
                peak = np.zeros(G) if x is None else np.abs(x[:, :, j]).max(axis=1)
                out[f"peak_{name}_{term}_torque_n_m"] = np.where(ok, peak, np.nan)
    if "settle_time" in plan.metrics:
        out["settle_time_s"] = np.where(ok, settle_times(tr.t, tr.qd_deg_s,
                                                         plan.settle_velocity_deg_s,
                                                         plan.settle_time_s), np.nan)
    return out


# --------------------------------------------------------------------------------------------
# One chunk
# --------------------------------------------------------------------------------------------
def compute_chunk(plan: SweepPlan, index: int, *, threads: int | None = None,
                  on_runs: Callable[[int], None] | None = None) -> Any:
    """Run chunk ``index`` of ``plan`` and return its rows as a :class:`pyarrow.Table`.

    A pure function of (plan, index): the same rows on any machine, in any process. ``threads``
    is the number of cores of the batch kernel (default: the dask worker's threads inside a
    dask task, else all cores); ``on_runs(n)`` is called after each batch of n runs.
    """
    import pyarrow as pa

    from limbsim.model.scenario import scenario_from_dict
    from limbsim.sim.solvers import FIXED_STEP

    if threads is None:
        threads = _dask_threads()
    lo, hi = plan.chunk_range(index)
    params = plan.parameters(lo, hi)
    n = hi - lo
    columns = plan.metric_columns()
    metric = {c: np.full(n, np.nan) for c in columns}
    status = np.empty(n, dtype=object)
    group_keys = [k for k in params if _batch_field(k, plan.joints) is None]
    groups: dict[tuple[Any, ...], list[int]] = {}
    if group_keys:
        for r, code in enumerate(zip(*(params[k].tolist() for k in group_keys), strict=True)):
            groups.setdefault(tuple(code), []).append(r)
    else:
        groups[()] = list(range(n))
    for code, members in groups.items():
        rows = np.asarray(members, dtype=np.int64)
        values = dict(zip(group_keys, code, strict=True))
        sc_dict = _set_values(plan.base, values)
        sim = sc_dict.setdefault("simulation", {})
        sim["settle"] = False
        dt = float(sim.get("dt_s", 1e-3))
        sim["save_every"] = max(1, int(round(plan.sample_interval_s / dt)))
        try:
            sc = scenario_from_dict(sc_dict)
        except InputError:
            status[rows] = "invalid"
            if on_runs:
                on_runs(len(rows))
            continue
        if sc.model in _BATCH_MODELS and sc.simulation.integrator in FIXED_STEP:
            batch_params = {k: v for k, v in params.items() if k not in group_keys}
            parts = _batch_trajectories(sc, batch_params, rows, threads)
        else:
            parts = _single_trajectories(sc_dict, {k: v for k, v in params.items()
                                                   if k not in group_keys}, rows)
        for sub_rows, tr in parts:
            status[sub_rows] = tr.status
            for name, arr in _metrics(plan, tr).items():
                metric[name][sub_rows] = arr
            if on_runs:
                on_runs(len(sub_rows))
    data: dict[str, Any] = {"run": np.arange(lo, hi, dtype=np.int64)}
    for key, arr in params.items():
        data[key] = arr.tolist() if arr.dtype == object else arr
    data["status"] = status.tolist()
    data.update(metric)
    return pa.table(data, schema=plan.schema())


def _dask_threads() -> int | None:
    """The current dask worker's thread count, or None outside a dask task."""
    if "distributed" not in sys.modules:
        return None
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ValueError, AttributeError):
        return None


# --------------------------------------------------------------------------------------------
# Running a sweep
# --------------------------------------------------------------------------------------------
@dataclass
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir
        The output directory.
    n_runs, n_chunks
        Size of the sweep.
    computed, skipped
        Chunk indices computed now, and found finished on disk (a resumed sweep).
    wall_time_s
        Time of this call.
    notes
        :meth:`SweepPlan.describe`.
    """

    out_dir: Path
    n_runs: int
    n_chunks: int
    computed: list[int]
    skipped: list[int]
    wall_time_s: float
    notes: list[str]

    @property
    def runs_per_s(self) -> float:
        """Runs computed per second in this call."""
        return self.computed_runs / self.wall_time_s if self.wall_time_s > 0 else math.inf

    computed_runs: int = 0


def part_path(out_dir: str | os.PathLike[str], index: int) -> Path:
    """The Parquet file of chunk ``index``."""
    return Path(out_dir) / "runs" / f"part-{index:06d}.parquet"


def _write_atomic(table: Any, path: Path) -> None:
    """Write ``table`` to ``path`` through a temporary file in the same folder and os.replace."""
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        pq.write_table(table, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _prepare(plan: SweepPlan, out_dir: Path) -> list[int]:
    """Create or check ``out_dir``; return the chunks already finished there."""
    manifest = out_dir / "sweep.json"
    info = {"digest": plan.digest, "n_runs": plan.n_runs, "n_chunks": plan.n_chunks,
            "chunk_size": plan.chunk_size, "columns": plan.schema().names,
            "spec": _jsonable(plan.spec), "base_scenario": _jsonable(plan.base)}
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, json.JSONDecodeError):
            old = {}
        if old.get("digest") != plan.digest:
            raise InputError("--out", str(out_dir), "a new directory, or the directory of this "
                             "same sweep (to resume it)",
                             "it holds the results of a different spec; choose another --out "
                             "or delete it")
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    if not manifest.exists():
        tmp = manifest.with_name(".sweep.json.tmp")
        tmp.write_text(json.dumps(info, indent=2) + "\n")
        os.replace(tmp, manifest)
    for stale in (out_dir / "runs").glob(".part-*.tmp-*"):
        stale.unlink(missing_ok=True)  # an interrupted write: its chunk is recomputed
    return [i for i in range(plan.n_chunks) if part_path(out_dir, i).exists()]


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=str))


def run_sweep(spec: str | os.PathLike[str] | Mapping[str, Any] | SweepPlan,
              out_dir: str | os.PathLike[str], *, workers: int | None = None,
              scheduler: str | None = None, client: Any = None, progress: bool | None = None,
              on_chunk: Callable[[int, Path], None] | None = None,
              log: Callable[[str], None] | None = None) -> SweepReport:
    """Run (or resume) a sweep; every chunk's rows go to ``out_dir/runs/part-NNNNNN.parquet``.

    Parameters
    ----------
    spec
        A spec path, a parsed spec, or a :class:`SweepPlan`.
    out_dir
        Output directory (created). If it holds this same sweep, finished chunks are kept and
        only the others are computed; a different sweep there is an error.
    workers
        In-process: cores of the batch kernel (default all).
    scheduler, client
        A dask.distributed scheduler address (``tcp://HOST:PORT``) or a connected
        ``distributed.Client``: each chunk is one task of the cluster, returned to this process,
        which writes it. A worker lost mid-task has its chunk rerun by dask elsewhere; since only
        this process writes, every row is written exactly once.
    progress
        Draw a progress bar on stderr (default: when stderr is a terminal).
    on_chunk
        Called with (chunk index, file) after each chunk file is written.
    log
        Where the plan's notes go (default: stderr when the progress bar is on).
    """
    start = time.perf_counter()
    plan = spec if isinstance(spec, SweepPlan) else load_spec(spec)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise InputError("--workers", workers, "an integer >= 1")
    if workers is not None and (scheduler is not None or client is not None):
        raise InputError("--workers", workers, "either --workers (in-process) or --scheduler")
    out = Path(out_dir)
    done = _prepare(plan, out)
    pending = [i for i in range(plan.n_chunks) if i not in set(done)]
    if progress is None:
        progress = sys.stderr.isatty()
    notes = plan.describe()
    emit = log or ((lambda s: print(s, file=sys.stderr)) if progress else None)
    if emit:
        for line in notes:
            emit(line)
        if done:
            emit(f"resuming: {len(done)} of {plan.n_chunks} chunk(s) already in {out}")
    already = sum(plan.chunk_range(i)[1] - plan.chunk_range(i)[0] for i in done)
    bar = Progress(plan.n_runs, "sweep", already=already, enabled=bool(progress))
    computed: list[int] = []
    new_runs = 0

    def finished(index: int, table: Any) -> None:
        nonlocal new_runs
        path = part_path(out, index)
        _write_atomic(table, path)
        computed.append(index)
        new_runs += table.num_rows
        if on_chunk:
            on_chunk(index, path)

    try:
        if scheduler is None and client is None:
            for index in pending:
                table = compute_chunk(plan, index, threads=workers, on_runs=bar.update)
                finished(index, table)
        else:
            _run_dask(plan, pending, scheduler, client, bar, finished)
    finally:
        bar.close()
    return SweepReport(out_dir=out, n_runs=plan.n_runs, n_chunks=plan.n_chunks,
                       computed=computed, skipped=done, wall_time_s=time.perf_counter() - start,
                       notes=notes, computed_runs=new_runs)


def _run_dask(plan: SweepPlan, pending: list[int], scheduler: str | None, client: Any,
              bar: Progress, finished: Callable[[int, Any], None]) -> None:
    """Each pending chunk as a task of a dask.distributed cluster; results written here."""
    from distributed import Client, as_completed

    own = client is None
    if own:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as exc:
            raise InputError("--scheduler", scheduler, "the address of a running "
                             "dask.distributed scheduler, e.g. tcp://10.0.0.5:8786",
                             str(exc)) from None
    try:
        token = plan.digest[:16]
        futures = {client.submit(compute_chunk, plan, i, key=f"limbsim-sweep-{token}-{i:06d}",
                                 retries=2): i for i in pending}
        for fut in as_completed(list(futures)):
            index = futures[fut]
            try:
                table = fut.result()
            except Exception as exc:  # a chunk that failed on every try: keep the others
                raise LimbsimError(f"chunk {index} failed on the cluster: {exc!r}; finished "
                                   "chunks are kept, run the sweep again to resume") from exc
            finished(index, table)
            bar.update(table.num_rows)
            fut.release()
    finally:
        if own:
            client.close()


def read_sweep(out_dir: str | os.PathLike[str]) -> Any:
    """All finished rows of a sweep directory as one :class:`pyarrow.Table`, sorted by run."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((Path(out_dir) / "runs").glob("part-*.parquet"))
    if not files:
        raise InputError("out_dir", str(out_dir), "a sweep directory with runs/part-*.parquet")
    table = pa.concat_tables([pq.read_table(f) for f in files])
    return table.sort_by("run")


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
def cli_run(args: Any) -> int:
    """``limbsim sweep SPEC.toml --out DIR [--workers N | --scheduler ADDR]``."""
    if args.workers is not None and args.scheduler is not None:
        raise InputError("--workers", args.workers, "either --workers or --scheduler, not both")
    report = run_sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=not getattr(args, "no_progress", False),
                       log=lambda s: print(s, file=sys.stderr))
    rate = report.runs_per_s
    print(f"{report.computed_runs:,} runs in {len(report.computed)} chunk(s) computed in "
          f"{report.wall_time_s:.1f} s ({rate:,.0f} runs/s); {len(report.skipped)} chunk(s) "
          "were already done")
    print(f"wrote {report.out_dir / 'runs'} ({report.n_chunks} Parquet file(s), "
          f"{report.n_runs:,} rows) and {report.out_dir / 'sweep.json'}")
    return 0


__all__ = ["Distribution", "METRICS", "PENDULUM_COLUMNS", "Progress", "SweepPlan", "SweepReport",
           "Trajectories", "compute_chunk", "load_spec", "part_path",
           "pendulum_metrics_batch", "read_sweep", "run_sweep", "settle_times"]
