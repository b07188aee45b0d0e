"""Reading a sweep spec: the TOML file (format: :mod:`limbsim.sweep`) parsed, every key and
every value a swept key takes checked before any run, as a :class:`~limbsim.sweep.plan.SweepPlan`."""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from limbsim.errors import InputError
from limbsim.sweep.distributions import Distribution
from limbsim.sweep.metrics import METRICS
from limbsim.sweep.plan import SweepPlan, _native, _set_values

#: Default runs per Parquet chunk.
DEFAULT_CHUNK_SIZE = 10_000
#: Largest allowed chunk size.
MAX_CHUNK_SIZE = 1_000_000
#: Default interval at which trajectories are kept for the metrics, s.
DEFAULT_SAMPLE_INTERVAL_S = 0.01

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
