"""From a scenario to a :class:`~limbsim.sim.result.Result`: the one path every front end takes.

    scenario -> subject -> segments -> chain -> kernel arrays -> integrator -> signals -> Result

:func:`run` takes a built-in scenario name, a TOML path or a :class:`~limbsim.model.scenario.Scenario`;
:func:`simulate` takes a chain and force parameters directly, for users of the Python API.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.errors import SimulationError
from limbsim.model.chain import Chain, SphericalKnee, build_chain
from limbsim.physics import codegen
from limbsim.physics.forces import RAD2DEG
from limbsim.physics.muscle import MUSCLE_ROW, Muscle, Stimulation
from limbsim.physics.rhs import ENERGY_GROWTH, N_QUAD, NONFINITE, SETTLED, SINGULAR, Structure
from limbsim.sim import solvers
from limbsim.sim.result import Result, build_columns

_STATUS = {0: "completed", SETTLED: "settled", NONFINITE: "diverged", ENERGY_GROWTH: "diverged",
           SINGULAR: "singular"}
_COUPLED_JOINTS = ("hip", "knee", "ankle")


def passive_rows(chain: Chain, passive: Mapping[str, Any] | None) -> np.ndarray:
    """Kernel rows [c, k1, k2, k3, k4, phi1, phi2] (SI, exponents per rad) per joint.

    ``passive`` maps joint name to an object with c, k1..k4, phi1_deg, phi2_deg and
    exponent_unit ("rad" or "deg"); a missing joint has no passive moment. With "deg" the
    course's exponent k2 (q_deg - phi1_deg) equals (180/pi) k2 (q - phi1): k2, k4 are scaled."""
    rows = np.zeros((chain.n, 7))
    rows[:, 5], rows[:, 6] = -1.0, 1.0
    for j, name in enumerate(chain.joints):
        p = (passive or {}).get(name)
        if p is None:
            continue
        scale = RAD2DEG if p.exponent_unit == "deg" else 1.0
        rows[j] = (p.c, p.k1, p.k2 * scale, p.k3, p.k4 * scale, math.radians(p.phi1_deg),
                   math.radians(p.phi2_deg))
    return rows


def active_rows(chain: Chain, active: Mapping[str, Any] | None) -> np.ndarray:
    """Kernel rows [kp, kd, offset, amplitude, omega, phase, limit] (SI) per joint.

    ``active`` maps joint name to an object with kp (N m/rad), kd (N m s/rad), offset_deg,
    amplitude_deg, frequency_hz, phase_deg and torque_limit_n_m (None: no limit)."""
    rows = np.zeros((chain.n, 7))
    rows[:, 6] = math.inf
    for j, name in enumerate(chain.joints):
        a = (active or {}).get(name)
        if a is None:
            continue
        limit = math.inf if a.torque_limit_n_m is None else a.torque_limit_n_m
        rows[j] = (a.kp, a.kd, math.radians(a.offset_deg), math.radians(a.amplitude_deg),
                   2.0 * math.pi * a.frequency_hz, math.radians(a.phase_deg), limit)
    return rows


def coupled_rows(chain: Chain, model: str = "none", fixed_deg: Mapping[str, float] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Indices of hip, knee, ankle in the chain for the Riener & Edrich model, and fixed angles
    (deg) for the joints the chain lacks (the seated knee: hip 90, ankle 0 by default)."""
    idx = np.full(3, -1, dtype=np.int64)
    fixed = np.array([90.0, 0.0, 0.0])
    if model == "riener-edrich-1999":
        for k, name in enumerate(_COUPLED_JOINTS):
            if name in chain.joints:
                idx[k] = chain.joints.index(name)
            elif fixed_deg and name in fixed_deg:
                fixed[k] = fixed_deg[name]
        if not (idx >= 0).any():
            raise ValueError("the Riener & Edrich model needs a hip, knee or ankle joint")
    elif model != "none":
        raise ValueError(f"unknown coupled passive model {model!r}")
    return idx, fixed


def kernel_model(chain: Chain, passive: np.ndarray, active: np.ndarray,
                 coupled: tuple[np.ndarray, np.ndarray], muscle: Muscle | None = None,
                 stimulation: Stimulation | None = None) -> tuple:
    """The tuple of arrays the compiled kernels take (layout in :mod:`limbsim.physics.rhs`)."""
    idx, fixed = coupled
    if muscle is not None:
        if muscle.joint not in chain.joints:
            raise ValueError(f"the muscle spans {muscle.joint!r}, which the {chain.kind} model "
                             f"lacks; joints: {', '.join(chain.joints)}")
        mrow = muscle.row(chain.joints.index(muscle.joint))
    else:
        mrow = np.zeros(MUSCLE_ROW)
    stim = stimulation if stimulation is not None else Stimulation()
    return (chain.A, chain.B, chain.Gs, chain.Gk, chain.sigma, float(chain.base_rad),
            np.ascontiguousarray(passive), np.ascontiguousarray(active),
            np.ascontiguousarray(idx), np.ascontiguousarray(fixed), mrow, stim.row(),
            np.ascontiguousarray(stim.times_s), np.ascontiguousarray(stim.values))


def initial_state(chain: Chain, q_rad: Sequence[float], qd_rad: Sequence[float],
                  activation: float = 0.0) -> np.ndarray:
    """State vector from joint angles and velocities (rad, rad/s): muscle at ``activation`` with
    full fitness, energy account at zero."""
    q = np.asarray(q_rad, dtype=float)
    qd = np.asarray(qd_rad, dtype=float)
    theta = chain.segment_angles(q)
    thd = np.cumsum(chain.sigma * qd)
    return np.concatenate([theta, thd, [activation, 1.0, 0.0], np.zeros(N_QUAD)])


def simulate(chain: Chain, *, initial_deg: Mapping[str, float] | None = None,
             initial_vel_deg_s: Mapping[str, float] | None = None,
             passive: Mapping[str, Any] | None = None, active: Mapping[str, Any] | None = None,
             coupled: str = "none", coupled_fixed_deg: Mapping[str, float] | None = None,
             solver: str = "rk4", dt: float = 1e-3, duration: float = 5.0, save_every: int = 1,
             settle_velocity_deg_s: float | None = None, settle_time_s: float = 0.5,
             energy_check: bool = True, rtol: float = 1e-9, atol: float = 1e-11,
             muscle: Muscle | None = None, stimulation: Stimulation | None = None,
             initial_activation: float = 0.0,
             scenario: Any = None, raise_on_divergence: bool = True) -> Result:
    """Simulate ``chain`` and return a :class:`Result` with every signal.

    Angles are clinical joint angles in degrees at this edge (missing joints start at 0).
    A run that diverges raises :class:`~limbsim.errors.SimulationError` whose ``result`` holds
    everything up to the last good state (unless ``raise_on_divergence`` is False)."""
    q0 = [math.radians((initial_deg or {}).get(j, 0.0)) for j in chain.joints]
    qd0 = [math.radians((initial_vel_deg_s or {}).get(j, 0.0)) for j in chain.joints]
    P = passive_rows(chain, passive)
    D = active_rows(chain, active)
    km = kernel_model(chain, P, D, coupled_rows(chain, coupled, coupled_fixed_deg), muscle,
                      stimulation)
    x0 = initial_state(chain, q0, qd0, initial_activation)
    settle = math.radians(settle_velocity_deg_s) if settle_velocity_deg_s is not None else None

    def columns_of(t: np.ndarray, x: np.ndarray) -> dict[str, np.ndarray]:
        return build_columns(km, chain.joints, t, x,
                             has_active=[bool(D[j, 0] or D[j, 1]) for j in range(chain.n)],
                             has_limit=[bool(math.isfinite(D[j, 6]) and (D[j, 0] or D[j, 1]))
                                        for j in range(chain.n)],
                             coupled=coupled != "none",
                             muscle_joint=chain.joints.index(muscle.joint) if muscle else None)

    # a first run of this structure compiles the columns' kernels alongside the integrator
    with codegen.compiling_alongside(Structure.of(km), lambda: columns_of(np.zeros(1), x0[None])):
        out = solvers.integrate(km, x0, solver=solver, dt=dt, duration=duration,
                                save_every=save_every, settle_velocity=settle,
                                settle_time=settle_time_s, energy_check=energy_check, rtol=rtol,
                                atol=atol)
    columns = columns_of(out.t, out.x)
    status = _STATUS[out.status]
    message = out.message
    if status in ("diverged", "singular"):
        t_stop = float(out.t[-1])
        state = ", ".join(f"{j} {columns[f'{j}_deg'][-1]:.6g} deg, "
                          f"{columns[f'{j}_vel_deg_s'][-1]:.6g} deg/s" for j in chain.joints)
        where = (f"step {out.nsteps}" if solver in solvers.FIXED_STEP
                 else f"output sample {out.t.shape[0] - 1}")
        message = (f"{message} after t = {t_stop:.6g} s ({where}); state at the stop: "
                   f"{state}. The result up to that point is kept.")
    stats: dict[str, Any] = {"integrator": solver, "duration_s": duration,
                             "save_every": save_every, "rhs_evaluations": out.nfev,
                             "wall_time_s": out.wall_time_s, "saved_samples": int(out.t.shape[0])}
    if solver in solvers.FIXED_STEP:
        stats.update(dt_s=dt, steps=out.nsteps)
    else:  # solve_ivp chooses its own steps; dt only spaces the output
        stats.update(output_interval_s=dt * save_every, rtol=rtol, atol=atol)
    result = Result(columns=columns, status=status, message=message, stats=stats,
                    joints=chain.joints, settle_time_s=out.settle_time_s, scenario=scenario)
    result.extra["model"] = {"kind": chain.kind, "table": chain.table,
                             "mass_kg": chain.subject.mass_kg, "height_m": chain.subject.height_m,
                             "gravity_m_s2": chain.gravity_m_s2}
    saturated = [j for j in chain.joints if f"{j}_active_saturated" in columns
                 and columns[f"{j}_active_saturated"].any()]
    if saturated:
        result.extra["torque_limit_hit"] = {
            j: float(columns[f"{j}_active_saturated"].mean()) for j in saturated}
    if raise_on_divergence and not result.ok:
        raise SimulationError(message, result)
    return result


def run(scenario: Any, overrides: Sequence[str] = (), *, raise_on_divergence: bool = True
        ) -> Result:
    """Run a scenario: a built-in name (``"knee-pendulum"``), a TOML path or a Scenario.

    ``overrides`` are ``key=value`` strings as for ``limbsim run --set``."""
    from limbsim.model.scenario import Scenario, load_scenario

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(
        str(scenario) if isinstance(scenario, Path) else scenario, list(overrides))
    if sc.model == "knee-spherical":
        return _run_spherical(sc, raise_on_divergence)
    chain, forces = scenario_model(sc)
    sim = sc.simulation
    return simulate(chain, initial_deg=sc.initial_angles_deg(),
                    initial_vel_deg_s=sc.initial_velocities_deg_s(), **forces,
                    solver=sim.integrator, dt=sim.dt_s, duration=sim.duration_s,
                    save_every=sim.save_every,
                    settle_velocity_deg_s=sim.settle_velocity_deg_s if sim.settle else None,
                    settle_time_s=sim.settle_time_s, energy_check=sim.energy_check,
                    rtol=sim.rtol, atol=sim.atol, scenario=sc,
                    raise_on_divergence=raise_on_divergence)


def scenario_model(sc: Any) -> tuple[Chain, dict[str, Any]]:
    """The chain of a (chain-model) scenario and its force keywords for :func:`simulate` and
    :class:`limbsim.sim.batch.Batch`: passive, active, coupled, coupled_fixed_deg, muscle,
    stimulation."""
    chain = build_chain(sc.model, sc.to_subject(), sc.subject.segments,
                        sc.environment.gravity_m_s2)
    coupled = sc.coupled_passive
    forces = {
        "passive": sc.resolved_passive(),
        "active": {name: spec.active for name, spec in sc.joints.items()
                   if spec.active is not None},
        "coupled": sc.coupled_model,
        "coupled_fixed_deg": ({"hip": coupled.hip_deg, "ankle": coupled.ankle_deg}
                              if coupled else None),
        "muscle": sc.muscle.build() if sc.muscle is not None else None,
        "stimulation": sc.stimulation.build() if sc.stimulation is not None else None,
    }
    return chain, forces


def simulate_spherical(model: SphericalKnee, *, theta_deg: float, phi_deg: float = 0.0,
                       theta_vel_deg_s: float = 0.0, phi_vel_deg_s: float = 0.0, dt: float = 1e-3,
                       duration: float = 5.0, save_every: int = 1, scenario: Any = None,
                       raise_on_divergence: bool = True) -> Result:
    """Swing the course's two-angle knee (:class:`~limbsim.model.chain.SphericalKnee`) under gravity
    with RK4. Columns: theta and phi (deg, deg/s), energies, and the azimuthal momentum
    J sin^2(theta) phidot, which the exact solution conserves."""
    import time

    x0 = np.radians([theta_deg, phi_deg, theta_vel_deg_s, phi_vel_deg_s])
    nsteps = int(round(duration / dt))
    out = np.empty((nsteps // save_every + 2, 4))
    start = time.perf_counter()
    status, nsaved, k = solvers.integrate_spherical(model.D, model.J, model.mgd, x0, dt, nsteps,
                                                    save_every, out)
    wall = time.perf_counter() - start
    X = out[:nsaved]
    steps = np.arange(nsaved) * save_every
    steps[-1] = min(steps[-1], k)
    t = steps * dt
    th, ph, thd, phd = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged tail is reported below
        kin = model.kinetic_energy(th, thd, phd)
        pot = model.potential_energy(th)
        columns = {"time_s": t, "theta_deg": np.degrees(th), "theta_vel_deg_s": np.degrees(thd),
                   "phi_deg": np.degrees(ph), "phi_vel_deg_s": np.degrees(phd),
                   "kinetic_energy_j": kin, "potential_energy_j": pot,
                   "dissipated_energy_j": np.zeros_like(t), "total_energy_j": kin + pot,
                   "azimuthal_momentum_kg_m2_s": model.azimuthal_momentum(th, phd)}
    state = _STATUS[int(status)]
    message = solvers._MESSAGES[int(status)]
    if state != "completed":
        message = (f"{message} after t = {t[-1]:.6g} s: theta {columns['theta_deg'][-1]:.6g} deg, "
                   f"phi speed {columns['phi_vel_deg_s'][-1]:.6g} deg/s (the two-angle knee is "
                   "singular on its polar axis). The result up to that point is kept.")
    result = Result(columns=columns, status=state, message=message,
                    stats={"integrator": "rk4", "dt_s": dt, "duration_s": duration,
                           "save_every": save_every, "steps": int(k), "rhs_evaluations": 4 * int(k),
                           "wall_time_s": wall, "saved_samples": int(nsaved)},
                    joints=("theta", "phi"), scenario=scenario)
    result.extra["model"] = {"kind": "knee-spherical", "table": model.table,
                             "mass_kg": model.subject.mass_kg, "height_m": model.subject.height_m,
                             "gravity_m_s2": model.gravity_m_s2}
    if raise_on_divergence and not result.ok:
        raise SimulationError(message, result)
    return result


def _run_spherical(sc: Any, raise_on_divergence: bool) -> Result:
    from limbsim.model.chain import build_spherical_knee

    model = build_spherical_knee(sc.to_subject(), sc.subject.segments, sc.environment.gravity_m_s2)
    ini = sc.initial
    sim = sc.simulation
    if sim.integrator != "rk4":
        from limbsim.errors import InputError

        raise InputError("simulation.integrator", sim.integrator, "rk4 for knee-spherical")
    return simulate_spherical(model, theta_deg=ini["theta_deg"], phi_deg=ini["phi_deg"],
                              theta_vel_deg_s=ini["theta_vel_deg_s"],
                              phi_vel_deg_s=ini["phi_vel_deg_s"], dt=sim.dt_s,
                              duration=sim.duration_s, save_every=sim.save_every, scenario=sc,
                              raise_on_divergence=raise_on_divergence)
