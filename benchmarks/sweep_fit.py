"""Sweep and fit benchmarks (issue #9), for ``make bench``.

Sweep: a population of knee-pendulum runs (body mass ~ normal(75, 12) kg truncated to 45..120,
height ~ uniform(1.55, 1.95) m), 5 s each, RK4 at dt 1 ms, every metric, chunks of 10,000 runs
written to Parquet, in-process on all cores. Run in a fresh interpreter, so that its peak
resident memory (``resource.getrusage``, ru_maxrss) is the sweep's own. Targets: 100,000 runs in
<= 30 s, peak memory <= 2 GB, and a step per core (everything included) at most 0.5x a single
knee-pendulum run's step measured in the same interpreter (issue #18).

Fit: c, k1, k3 of the knee pendulum (release angle fixed) to a synthetic 8 s trace at 100 Hz with
0.5 deg noise; the same with the release angle; and the default fit, ``auto``: all five model
families (passive, tone, tone-srs, reflex-velocity, reflex-force) with their release angles,
compared by BIC, on the spastic child's trace (knee-pendulum-spastic, 0.3 deg noise). Target:
<= 10 s each. The kernels are compiled (or loaded from numba's disk cache) before timing.

Usage::

    python benchmarks/sweep_fit.py [--runs N] [--no-sweep] [--no-fit] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

SWEEP_RUNS = 100_000
SWEEP_TARGET_S = 30.0
#: the sweep's cost of a step per core (metrics and Parquet included) / a single run's step
PER_CORE_TARGET = 0.5
MEMORY_TARGET_MB = 2048.0
FIT_TARGET_S = 10.0
DURATION_S = 5.0
DT_S = 1e-3


def population_spec(runs: int) -> dict:
    return {"base": "knee-pendulum", "set": [f"simulation.duration_s={DURATION_S}",
                                             f"simulation.dt_s={DT_S}"],
            "seed": 1, "samples": runs,
            "sample": {"subject.mass_kg": {"dist": "normal", "mean": 75.0, "sd": 12.0,
                                           "min": 45.0, "max": 120.0},
                       "subject.height_m": {"dist": "uniform", "low": 1.55, "high": 1.95}},
            "output": {"chunk_size": 10_000}}


def sweep_child(runs: int, out: str) -> dict:
    """In a fresh interpreter: warm the kernel, run the sweep, report time and peak memory."""
    import limbsim
    from limbsim.sim.batch import Batch
    from limbsim.sweep import read_sweep, run_sweep

    Batch.from_scenario("knee-pendulum").run(64, duration=0.05, keep="every")  # lanes too
    single = limbsim.load_scenario("knee-pendulum", [f"simulation.duration_s={DURATION_S}",
                                                     f"simulation.dt_s={DT_S}"])
    limbsim.run(single)
    single_ns = min(limbsim.run(single).stats["wall_time_s"] for _ in range(5)) / (
        DURATION_S / DT_S) * 1e9
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    start = time.perf_counter()
    report = run_sweep(population_spec(runs), out)
    wall = time.perf_counter() - start
    rows = read_sweep(out)
    statuses = set(rows.column("status").to_pylist())
    cores = os.cpu_count() or 1
    steps = runs * int(round(DURATION_S / DT_S))
    return {"runs": runs, "wall_s": wall, "runs_per_s": runs / wall,
            "ns_per_step_per_core": wall * cores / steps * 1e9, "cores": cores,
            "single_run_ns_per_step": single_ns,
            "per_core_over_single": wall * cores / steps * 1e9 / single_ns,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "rss_after_warmup_mb": rss_before, "rows": rows.num_rows,
            "statuses": sorted(statuses), "chunks": report.n_chunks}


def bench_sweep(runs: int) -> dict:
    with tempfile.TemporaryDirectory() as out:
        code = ("import json, sys; sys.path.insert(0, 'benchmarks'); import sweep_fit; "
                f"print(json.dumps(sweep_fit.sweep_child({runs}, {out!r})))")
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, cwd=os.path.dirname(os.path.dirname(
                                  os.path.abspath(__file__))))
    result: dict = json.loads(proc.stdout.strip().splitlines()[-1])
    result["target_s"] = SWEEP_TARGET_S * runs / SWEEP_RUNS
    result["memory_target_mb"] = MEMORY_TARGET_MB
    return result


def bench_fit() -> dict:
    import numpy as np
    from scipy.interpolate import CubicSpline

    import limbsim
    from limbsim.analysis.fit import fit_pendulum
    from limbsim.sim.batch import Batch

    Batch.from_scenario("knee-pendulum").run(64, duration=0.05, keep="every")  # lanes too
    truth = {"c": 0.6, "k1": 8.0, "k3": 4.0}
    res = limbsim.run("knee-pendulum", [f"joints.knee.passive.{k}={v}" for k, v in truth.items()]
                      + ["simulation.duration_s=8", "simulation.dt_s=0.0005"])
    t = np.arange(0.0, 8.0, 0.01)
    y = CubicSpline(res.t, res["knee_deg"])(t) + np.random.default_rng(0).normal(0, 0.5, t.size)
    spastic = limbsim.run("knee-pendulum-spastic", ["simulation.duration_s=8"])
    y5 = spastic["knee_deg"][: 10 * t.size : 10] + np.random.default_rng(0).normal(0, 0.3, t.size)
    fit_pendulum(t[:200], y5[:200], mass_kg=38.0, height_m=1.45, starts=2, refine=1)  # compile
    out: dict = {"samples": int(t.size), "target_s": FIT_TARGET_S}
    cases = (("c,k1,k3", y, {"initial_deg": 0.0, "fit": "c,k1,k3"}, (70.0, 1.72)),
             ("c,k1,k3,initial_deg", y, {"fit": "c,k1,k3"}, (70.0, 1.72)),
             ("auto (5 families)", y5, {}, (38.0, 1.45)))
    for label, data, kwargs, (mass, height) in cases:
        start = time.perf_counter()
        fit = fit_pendulum(t, data, mass_kg=mass, height_m=height, **kwargs)
        wall = time.perf_counter() - start
        out[label] = {"wall_s": wall, "batch_calls": fit.evaluations,
                      "simulated_variants": fit.simulations, "model": fit.model,
                      "rms_residual_deg": fit.rms_residual_deg,
                      "z_scores": {n: (fit.values[n] - truth.get(n, 0.0)) / fit.standard_errors[n]
                                   for n in fit.names} if label != "auto (5 families)" else {}}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=SWEEP_RUNS)
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--no-fit", action="store_true")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    from limbsim._jit import target_isa

    isa = target_isa()
    results: dict = {"isa": isa}
    if not args.no_sweep:
        s = results["sweep"] = bench_sweep(args.runs)
        if not args.json:
            print(f"sweep: {s['runs']:,} knee-pendulum runs of {DURATION_S:g} s (dt {DT_S:g} s) "
                  f"in {s['wall_s']:.1f} s on {s['cores']} cores ({s['runs_per_s']:,.0f} runs/s, "
                  f"{s['ns_per_step_per_core']:.0f} ns per step per core, all included); target "
                  f"{s['target_s']:.0f} s: {'met' if s['wall_s'] <= s['target_s'] else 'MISSED'}"
                  f" ({isa})")
            ratio = s["per_core_over_single"]
            print(f"sweep: a step per core {ratio:.2f}x a single run's step "
                  f"({s['single_run_ns_per_step']:.0f} ns); target {PER_CORE_TARGET:g}x: "
                  f"{'met' if ratio <= PER_CORE_TARGET else 'MISSED'} ({isa})")
            print(f"sweep: peak resident memory {s['peak_rss_mb']:.0f} MB (after the kernel "
                  f"warm-up {s['rss_after_warmup_mb']:.0f} MB); target {MEMORY_TARGET_MB:.0f} MB: "
                  f"{'met' if s['peak_rss_mb'] <= MEMORY_TARGET_MB else 'MISSED'}; rows "
                  f"{s['rows']:,}, statuses {', '.join(s['statuses'])}")
    if not args.no_fit:
        f = results["fit"] = bench_fit()
        if not args.json:
            for label in ("c,k1,k3", "c,k1,k3,initial_deg", "auto (5 families)"):
                r = f[label]
                print(f"fit {label} to an 8 s trace ({f['samples']} samples): {r['wall_s']:.2f} s "
                      f"({r['batch_calls']} batch calls, {r['simulated_variants']} simulated "
                      f"variants), RMS residual {r['rms_residual_deg']:.3f} deg; target "
                      f"{FIT_TARGET_S:.0f} s: {'met' if r['wall_s'] <= FIT_TARGET_S else 'MISSED'}"
                      f" ({isa})")
    if args.json:
        print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
