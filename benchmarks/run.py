"""limbsim benchmarks, run by ``make bench``: one process, side by side, ratios reported.

Every comparison runs the same model with the same integrator and step in this one process;
these machines are noisy, so each timing is the best of ``REPEATS`` and ratios are computed
within the run. Results are printed as a table with the instruction set the kernels were
compiled for (AVX-512, AVX2, NEON: :func:`limbsim._jit.target_isa`) beside every number, followed
by each target of issues #7, #17, #18 and #20 (``TARGETS``, ratios within the run) as met or missed by how
much, and written to ``benchmarks/results-<isa>.json`` so that they can be compared across
commits. ``make bench ISA=avx2`` compiles for Haswell (AVX2, 4 doubles per vector) on any x86-64
machine, into a cache of its own: the same cores, so it shows what the vector width costs, not
what a slower core does.

Cases (issues 3, 4 and 7):
- arm: the course arm (BW 70 kg, BH 1.72 m) with joint damping c = 0.2/0.3/0.1 N m s/rad from
  joint angles 35/-15/-10 deg, RK4, dt 1 ms, 10 s: limbsim, MuJoCo ``mj_step`` loop and
  ``mujoco.rollout`` (same MJCF), OpenSim's Manager (same model as .osim; default integrator and
  fixed 1 ms steps of its Runge-Kutta-Merson), and their agreement;
- arm-springs-pd: the arm-active-1 scenario (course springs with exponents per degree, PD
  tracking) against MuJoCo with the springs in a passive callback (PD as well);
- batch: 10,000 variants x 1 s of the damped arm: limbsim's batch (both cores) against
  ``mujoco.rollout`` with 2 threads; and the same batch of the springs + PD arm (limbsim only:
  ``mujoco.rollout`` takes no Python callback);
- knee-extension: 10 s at 1 ms with muscle, activation and passive moments;
- knee batches: 10,000 knee-pendulum variants x 1 s (per core, against the single step) and
  10,000 knee-extension variants with the muscle in the vector lanes (against the pendulum's),
  and with its muscle as a De Groote muscle on an elastic tendon (against the same on a rigid
  one: the cost of the tendon's state and of the fiber's Newton solve);
- knee-pendulum: limbsim against MuJoCo (passive moment in a callback);
- optimize: ``limbsim optimize knee-reach-hold`` (50 knots, 6 s at 1 ms; issue #20): the
  search's wall time, and one of its Jacobians (51 runs) through a padded block of lanes against
  the same runs by the single-run kernel on every core;
- cli: ``limbsim run knee-pendulum --no-figures`` wall time, cold (an empty JIT cache, best of
  two) and warm;
- floor: an arithmetic floor for one RK4 step of the arm (measured cost of its transcendental
  calls, square roots and divisions, plus its flops), and each limbsim time's ratio to it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

# The OpenSim peer is in validation/ at the repository root, not in the installed package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

REPEATS = 5
DT_S = 1e-3
START_DEG = {"shoulder": 35.0, "elbow": -15.0, "wrist": -10.0}
DAMPING = {"shoulder": 0.2, "elbow": 0.3, "wrist": 0.1}
#: The targets of issues #7, #17, #18 and #20, each a ratio of two measurements of this run (or an
#: agreement): (name, case, measure, divided by (case, measure) or None, bound, "max"/"min").
TARGETS = (("arm vs mujoco.rollout", "arm", "ratio_rollout_over_limbsim", None, 25.0, "min"),
           ("arm agrees with MuJoCo, rad", "arm", "max_abs_diff_rad_vs_mujoco", None, 1e-10, "max"),
           ("springs+PD agrees with MuJoCo, rad", "arm-springs-pd", "max_abs_diff_rad_vs_mujoco",
            None, 1e-10, "max"),
           ("springs+PD single / arm single", "arm-springs-pd", "limbsim_ns_per_step",
            ("arm", "limbsim_ns_per_step"), 1.8, "max"),
           ("batch vs mujoco.rollout (2 threads)", "batch", "ratio_rollout_over_limbsim", None,
            100.0, "min"),
           ("batch springs+PD / batch damped arm", "batch-springs-pd", "limbsim_ns_per_sim_step",
            ("batch", "limbsim_ns_per_sim_step"), 2.0, "max"),
           ("knee-pendulum batch per core / single step", "knee-pendulum-batch",
            "ns_per_sim_step_per_core", ("knee-pendulum", "limbsim_ns_per_step"), 0.3, "max"),
           ("knee-extension batch / knee-pendulum batch", "knee-extension-batch",
            "ns_per_sim_step", ("knee-pendulum-batch", "ns_per_sim_step"), 2.0, "max"),
           ("elastic-tendon batch / rigid De Groote batch", "knee-extension-elastic-batch",
            "ns_per_sim_step", ("knee-extension-degroote-batch", "ns_per_sim_step"), 2.5, "max"),
           ("knee extension 10 s / knee-pendulum 10 s", "knee-extension", "limbsim_10s_ms",
            ("knee-pendulum", "limbsim_10s_ms"), 2.5, "max"),
           ("knee reach-hold optimised (50 knots), s", "optimize-reach-hold", "search_s", None,
            20.0, "max"),
           ("optimize Jacobian: padded lanes / single-run kernel", "optimize-reach-hold",
            "jacobian_lanes_ms", ("optimize-reach-hold", "jacobian_single_kernel_ms"), 1.0,
            "max"),
           ("CLI warm, s", "cli_knee_pendulum", "warm_s", None, 1.0, "max"),
           ("CLI cold, s", "cli_knee_pendulum", "cold_s", None, 6.0, "max"))
def results_path(isa: str) -> Path:
    """benchmarks/results-<isa>.json: one file per instruction set, to compare across commits."""
    return Path(__file__).with_name(f"results-{isa.lower().replace('-', '').split()[0]}.json")


def _best(fn: Any, repeats: int = REPEATS) -> float:
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return float(best)


def _damping() -> dict[str, SimpleNamespace]:
    return {j: SimpleNamespace(c=c, k1=0.0, k2=0.0, k3=0.0, k4=0.0, phi1_deg=-1.0, phi2_deg=1.0,
                               exponent_unit="rad") for j, c in DAMPING.items()}


def _arm() -> Any:
    from limbsim.model.chain import build_chain
    from limbsim.model.subject import Subject

    return build_chain("arm", Subject(70.0, 1.72), "course", 9.81)


def _kernel(chain: Any, passive: Any) -> tuple[Any, np.ndarray]:
    """The kernel model of ``chain`` with ``passive`` moments, and its state at START_DEG."""
    from limbsim.sim.simulation import kernel_model, state_layout

    km = kernel_model(chain, joint_terms={"passive": passive})
    x0 = state_layout(chain, km).initial(chain.sigma, chain.base_rad,
                                         np.radians(list(START_DEG.values())), np.zeros(chain.n))
    return km, x0


def limbsim_run(km: Any, x0: np.ndarray, duration: float, final_only: bool = False) -> float:
    """Best wall time of the compiled integrator alone, s."""
    from limbsim.sim import solvers

    steps = int(round(duration / DT_S))
    solvers.integrate(km, x0, dt=DT_S, duration=duration)  # compile or load from cache
    return min(solvers.integrate(km, x0, dt=DT_S, duration=duration,
                                 save_every=steps if final_only else 1).wall_time_s
               for _ in range(REPEATS))


def mujoco_model(chain: Any, passive: Any) -> Any:
    import mujoco

    from limbsim.io.export.mjcf import chain_to_mjcf

    return mujoco.MjModel.from_xml_string(chain_to_mjcf(chain, passive=passive, timestep=DT_S))


def mujoco_loop(model: Any, q0: np.ndarray, steps: int) -> tuple[float, np.ndarray]:
    import mujoco

    data = mujoco.MjData(model)

    def go() -> None:
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q0
        for _ in range(steps):
            mujoco.mj_step(model, data)

    wall = _best(go)
    return wall, data.qpos.copy()


def mujoco_rollout(model: Any, q0: np.ndarray, steps: int, nbatch: int, nthread: int) -> float:
    import mujoco
    from mujoco import rollout

    datas = [mujoco.MjData(model) for _ in range(nthread)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    d = datas[0]
    d.qpos[:] = q0
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, d, state0, spec)
    init = np.tile(state0, (nbatch, 1))
    rollout.rollout(model, datas, init, nstep=2)  # warm the pool
    return _best(lambda: rollout.rollout(model, datas, init, nstep=steps), repeats=3)


def bench_arm(report: dict[str, Any]) -> None:
    chain = _arm()
    km, x0 = _kernel(chain, _damping())
    q0 = np.radians(list(START_DEG.values()))
    steps = 10_000
    ls = limbsim_run(km, x0, 10.0)
    case: dict[str, Any] = {"limbsim_ns_per_step": ls / steps * 1e9,
                            "limbsim_final_only_ns_per_step":
                                limbsim_run(km, x0, 10.0, final_only=True) / steps * 1e9}
    try:
        model = mujoco_model(chain, _damping())
    except ImportError:
        report["arm"] = case
        return
    wall, q_mj = mujoco_loop(model, q0, steps)
    case["mujoco_mj_step_ns_per_step"] = wall / steps * 1e9
    case["mujoco_rollout_ns_per_step"] = mujoco_rollout(model, q0, steps, 1, 1) / steps * 1e9
    from limbsim.sim import solvers

    res = solvers.integrate(km, x0, dt=DT_S, duration=10.0, save_every=steps)
    q_ls = chain.joint_angles(res.x[-1, :3])
    case["max_abs_diff_rad_vs_mujoco"] = float(np.abs(q_ls - q_mj).max())
    case["ratio_rollout_over_limbsim"] = case["mujoco_rollout_ns_per_step"] / case["limbsim_ns_per_step"]
    case.update(bench_opensim(chain, q0, q_ls, steps))
    if "opensim_default_ns_per_limbsim_step" in case:
        case["ratio_opensim_default_over_limbsim"] = (case["opensim_default_ns_per_limbsim_step"]
                                                      / case["limbsim_ns_per_step"])
    report["arm"] = case


def bench_opensim(chain: Any, q0: np.ndarray, q_limbsim: np.ndarray, steps: int
                  ) -> dict[str, float]:
    """The same arm in OpenSim (exported .osim): Manager with its default integrator and
    accuracy, and fixed 1 ms steps; wall time per limbsim step (10 s = 10,000 steps)."""
    from validation.peers import OpenSimPeer

    try:
        peer = OpenSimPeer(chain, _damping())
    except ImportError:
        return {}
    osim = peer.osim
    out: dict[str, float] = {}
    for label, fixed in (("default", False), ("fixed_1ms", True)):
        def go(fixed: bool = fixed) -> np.ndarray:
            peer.set_state(q0)
            peer.state.setTime(0.0)
            manager = osim.Manager(peer.model)
            if fixed:
                manager.setIntegratorMethod(osim.Manager.IntegratorMethod_RungeKuttaMerson)
                manager.setIntegratorFixedStepSize(DT_S)
            manager.initialize(peer.state)
            final = manager.integrate(10.0)  # owned by the manager: read it before it goes
            return np.array([c.getValue(final) for c in peer.coordinates])

        wall = _best(go, repeats=2)
        q = go()
        out[f"opensim_{label}_ns_per_limbsim_step"] = wall / steps * 1e9
        out[f"opensim_{label}_max_abs_diff_rad"] = float(np.abs(q - q_limbsim).max())
    return out


class _SpringsAndPD:
    """MuJoCo passive callback for arm-active-1: limbsim's elastic moments (the export's own
    callback) plus the PD tracking torque of :func:`limbsim.physics.terms.pd.pd_torque` at
    ``data.time`` (MuJoCo's RK4 sets it to each stage's time)."""

    def __init__(self, elastic: Any, pd: np.ndarray) -> None:
        self.elastic = elastic
        self.kp, self.kd, self.offset, self.amp, self.omega, self.phase, self.limit = pd.T

    def __call__(self, model: Any, data: Any) -> None:
        self.elastic(model, data)
        arg = self.omega * data.time + self.phase
        target = self.offset + self.amp * np.sin(arg)
        target_vel = self.amp * self.omega * np.cos(arg)
        tau = self.kp * (target - data.qpos) + self.kd * (target_vel - data.qvel)
        data.qfrc_passive[:] += np.clip(tau, -self.limit, self.limit)


def bench_arm_springs_pd(report: dict[str, Any]) -> None:
    import limbsim
    from limbsim.sim.batch import Batch

    sc = limbsim.load_scenario("arm-active-1", ["simulation.duration_s=10",
                                                f"simulation.dt_s={DT_S}"])
    b = Batch.from_scenario(sc)
    res = limbsim.run(sc)  # warm
    best = min(limbsim.run(sc).stats["wall_time_s"] for _ in range(REPEATS))
    case: dict[str, Any] = {"limbsim_ns_per_step": best / 10_000 * 1e9}
    try:
        from limbsim.io.export.mjcf import installed_passive_callback, mujoco_passive_callback

        passive = sc.resolved_passive()
        model = mujoco_model(b.chain, passive)
        q0 = np.radians([res[f"{j}_deg"][0] for j in b.chain.joints])
        from limbsim.physics.model import term_rows
        from limbsim.physics.terms import by_name

        pd = term_rows(by_name("active"), b.km.joints)
        callback = _SpringsAndPD(mujoco_passive_callback(b.chain, passive), pd)
        with installed_passive_callback(callback):
            wall, q_mj = mujoco_loop(model, q0, 10_000)
    except ImportError:
        report["arm-springs-pd"] = case
        return
    q_ls = np.radians([res[f"{j}_deg"][-1] for j in b.chain.joints])
    case["mujoco_mj_step_with_callback_ns_per_step"] = wall / 10_000 * 1e9
    case["ratio_mujoco_over_limbsim"] = case["mujoco_mj_step_with_callback_ns_per_step"] / case[
        "limbsim_ns_per_step"]
    case["max_abs_diff_rad_vs_mujoco"] = float(np.abs(q_ls - q_mj).max())
    report["arm-springs-pd"] = case


def bench_batch(report: dict[str, Any]) -> None:
    from limbsim.sim.batch import Batch

    chain = _arm()
    b = Batch(chain, passive=_damping())
    n, steps = 10_000, 1000
    init = {j: np.full(n, v) for j, v in START_DEG.items()}
    b.run(64, initial_deg={j: np.full(64, v) for j, v in START_DEG.items()}, duration=1.0)
    wall = _best(lambda: b.run(n, initial_deg=init, duration=1.0, keep="final"), repeats=3)
    case: dict[str, Any] = {"limbsim_ns_per_sim_step": wall / (n * steps) * 1e9}
    try:
        model = mujoco_model(chain, _damping())
        mj = mujoco_rollout(model, np.radians(list(START_DEG.values())), steps, n, 2)
        case["mujoco_rollout_2_threads_ns_per_sim_step"] = mj / (n * steps) * 1e9
        case["ratio_rollout_over_limbsim"] = mj / wall
    except ImportError:
        pass
    report["batch"] = case
    # the springs + PD arm (arm-active-1) as a batch: its PD targets run in the lanes too
    pd = Batch.from_scenario("arm-active-1")
    pd.run(64, duration=1.0)
    wall = _best(lambda: pd.run(n, duration=1.0, keep="final"), repeats=3)
    report["batch-springs-pd"] = {"limbsim_ns_per_sim_step": wall / (n * steps) * 1e9}


def bench_knee(report: dict[str, Any]) -> None:
    import limbsim

    sc = limbsim.load_scenario("knee-extension", ["simulation.duration_s=10"])
    limbsim.run(sc)
    ext = min(limbsim.run(sc).stats["wall_time_s"] for _ in range(REPEATS))
    report["knee-extension"] = {"limbsim_10s_ms": ext * 1e3}
    pend = limbsim.load_scenario("knee-pendulum")
    limbsim.run(pend)
    pw = min(limbsim.run(pend).stats["wall_time_s"] for _ in range(REPEATS))
    case: dict[str, Any] = {"limbsim_ns_per_step": pw / 10_000 * 1e9, "limbsim_10s_ms": pw * 1e3}
    try:
        from limbsim.io.export.mjcf import installed_passive_callback, mujoco_passive_callback
        from limbsim.model.chain import build_chain
        from limbsim.model.scenario import resolved_passive
        from limbsim.model.subject import Subject

        chain = build_chain("knee", Subject(70.0, 1.72), "winter", 9.81)
        passive = resolved_passive(pend)
        model = mujoco_model(chain, passive)
        with installed_passive_callback(mujoco_passive_callback(chain, passive)):
            wall, _ = mujoco_loop(model, np.zeros(1), 10_000)
        case["mujoco_mj_step_with_callback_ns_per_step"] = wall / 10_000 * 1e9
    except ImportError:
        pass
    report["knee-pendulum"] = case


def bench_knee_batch(report: dict[str, Any]) -> None:
    """10,000 knee-pendulum variants (body mass 60..90 kg) x 1 s on every core, against the
    single run of bench_knee (issue #18): the cost of a step per core; and 10,000 variants of
    the knee extension with its muscle (Fmax 800..1600 N as well), against the pendulum batch
    (issue #17), also with a De Groote muscle on a rigid and on an elastic tendon. The batches
    alternate, each timing the best of its runs."""
    import limbsim
    from limbsim.physics.terms.muscle import M_FMAX
    from limbsim.sim.batch import Batch

    n, steps = 10_000, 1000
    mass = np.linspace(60.0, 90.0, n)
    pendulum = Batch.from_scenario("knee-pendulum")
    fmax = {M_FMAX: np.linspace(800.0, 1600.0, n)}
    degroote = ["muscle.model=degroote-fregly-2016", "muscle.force_length=degroote-fregly-2016"]
    extensions = {"knee-extension-batch": [], "knee-extension-degroote-batch": degroote,
                  "knee-extension-elastic-batch": degroote + ["muscle.tendon=degroote-fregly-2016"]}
    runs = {"knee-pendulum-batch": lambda: pendulum.run(n, duration=1.0, mass_kg=mass)}
    for case, over in extensions.items():
        b = Batch.from_scenario(limbsim.load_scenario("knee-extension", over))
        runs[case] = lambda b=b: b.run(n, duration=1.0, mass_kg=mass, muscle=fmax)
    best = dict.fromkeys(runs, np.inf)
    for _ in range(REPEATS):
        for case, run in runs.items():
            best[case] = min(best[case], run().wall_time_s)  # the first compiles or loads
    cores = os.cpu_count() or 1
    for case, wall in best.items():
        report[case] = {"ns_per_sim_step": wall / (n * steps) * 1e9,
                        "ns_per_sim_step_per_core": wall * cores / (n * steps) * 1e9}


def bench_optimize(report: dict[str, Any]) -> None:
    """The built-in knee-reach-hold optimised (issue #20: under 20 s on 2 cores): the search's
    wall time, best of two after a first call that compiles or loads the kernels; and one
    Jacobian (51 runs of 6 s) in a block of 64 lanes against the same runs by the single-run
    kernel (unpadded, every core), which says whether padding to a block pays."""
    from limbsim.optimize import load_spec, optimize
    from limbsim.optimize import problem as prob

    def quiet(_line: str) -> None:
        pass

    optimize("knee-reach-hold", figures=False, log=quiet)
    res = min((optimize("knee-reach-hold", figures=False, log=quiet) for _ in range(2)),
              key=lambda r: r.wall_time_s)
    p = prob.Problem(load_spec("knee-reach-hold"))
    x = res.x
    lanes = _best(lambda: p.jacobian(x), 3)
    pad, prob.PAD_FROM = prob.PAD_FROM, 10**9
    try:
        single = _best(lambda: p.jacobian(x), 3)
    finally:
        prob.PAD_FROM = pad
    report["optimize-reach-hold"] = {
        "search_s": res.wall_time_s, "iterations": res.iterations, "runs": res.runs,
        "objective": res.objective, **res.comparison,
        "jacobian_lanes_ms": lanes * 1e3, "jacobian_single_kernel_ms": single * 1e3}


def bench_cli(report: dict[str, Any]) -> None:
    """`limbsim run knee-pendulum --no-figures` as a user starts it: cold (an empty JIT cache,
    best of two fresh caches) and then warm (best of three on the second cache), with Python's
    default bytecode caching (some sandboxes turn it off with ``PYTHONDONTWRITEBYTECODE``; every
    run then compiles limbsim's sources again, ~0.05 s)."""
    exe = [sys.executable, "-m", "limbsim", "run", "knee-pendulum", "--no-figures"]
    base = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory() as tmp:
        cold = np.inf
        for attempt in range(2):
            env = dict(base, NUMBA_CACHE_DIR=str(Path(tmp) / f"cache{attempt}"))
            t = time.perf_counter()
            subprocess.run(exe + ["--out", str(Path(tmp) / "a")], env=env, check=True,
                           capture_output=True)
            cold = min(cold, time.perf_counter() - t)
        warm = _best(lambda: subprocess.run(exe + ["--out", str(Path(tmp) / "b")], env=env,
                                            check=True, capture_output=True), repeats=3)
    report["cli_knee_pendulum"] = {"cold_s": cold, "warm_s": warm}


def bench_floor(report: dict[str, Any]) -> None:
    """Cost of one RK4 step of the 3-link arm if only its arithmetic counted."""
    from numba import njit

    from limbsim.physics import elementary

    @njit
    def trig_cost(x: np.ndarray) -> float:
        acc = 0.0
        for v in x:
            s, c = elementary.sincos(v)
            acc += s + c
        return acc

    @njit
    def sqrt_div_cost(x: np.ndarray) -> float:
        acc = 0.0
        for v in x:
            acc += np.sqrt(v) + 1.0 / v
        return acc

    x = np.linspace(0.1, 3.0, 1_000_000)
    trig_cost(x[:10])
    sqrt_div_cost(x[:10])
    t_sc = _best(lambda: trig_cost(x)) / x.size
    t_sd = _best(lambda: sqrt_div_cost(x)) / x.size
    flop = 0.3e-9  # ~3 GHz, one dependent flop per cycle (generous)
    per_rhs = 3 * t_sc + 3 * t_sd + 2 * t_sd + 90 * flop  # sincos x3, Cholesky sqrt x3, divs
    floor = 4 * per_rhs + 30 * flop
    case = {"sincos_ns": t_sc * 1e9, "sqrt_plus_div_ns": t_sd * 1e9,
            "rk4_step_floor_ns": floor * 1e9}
    arm = report.get("arm", {}).get("limbsim_ns_per_step")
    if arm:
        case["arm_ratio_to_floor"] = arm / (floor * 1e9)
    report["floor"] = case


def main() -> int:
    from limbsim._jit import target_isa

    isa = target_isa()
    report: dict[str, Any] = {"machine": {"cpus": os.cpu_count(), "isa": isa}, "dt_s": DT_S}
    for bench in (bench_arm, bench_arm_springs_pd, bench_batch, bench_knee, bench_knee_batch,
                  bench_optimize, bench_cli, bench_floor):
        t = time.perf_counter()
        bench(report)
        print(f"[{bench.__name__} {time.perf_counter() - t:.1f} s]", file=sys.stderr)
    results = results_path(isa)
    results.write_text(json.dumps(report, indent=2) + "\n")
    print(f"{'case':<22} {'measure':<44} {'value':>12}  isa")
    for case, values in report.items():
        if not isinstance(values, dict) or case == "machine":
            continue
        for key, value in values.items():
            shown = f"{value:12.4g}" if isinstance(value, float) else f"{value!s:>12}"
            print(f"{case:<22} {key:<44} {shown}  {isa}")
    for name, case, measure, over, bound, kind in TARGETS:
        got = report.get(case, {}).get(measure)
        if over is not None and got is not None:
            base = report.get(over[0], {}).get(over[1])
            got = got / base if base else None
        if got is None:
            print(f"target {name}: not measured (a peer is not installed)")
            continue
        met = got <= bound if kind == "max" else got >= bound
        short = got / bound if kind == "max" else bound / got
        verdict = "met" if met else f"missed by {short:.2f}x"
        print(f"target {name}: {got:.4g} vs {kind} {bound:.4g} ({isa}): {verdict}")
    print(f"wrote {results}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
