"""From a scenario to a :class:`~limbsim.sim.result.Result`: the one path every front end takes.

    scenario -> subject -> segments -> chain -> kernel arrays -> integrator -> signals -> Result

:func:`run` takes a built-in scenario name, a TOML path or a :class:`~limbsim.model.scenario.Scenario`;
:func:`simulate` takes a chain and force parameters directly, for users of the Python API.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.errors import InputError, SimulationError
from limbsim.model.chain import Chain, SphericalKnee, spherical_passive_problem
from limbsim.model.muscles import Muscle, Stimulation
from limbsim.physics import codegen
from limbsim.physics import model as physics_model
from limbsim.physics.model import (
    KernelModel,
    StateLayout,
    Structure,
    joint_rows,
    model_row,
    term_rows,
)
from limbsim.physics.status import ENERGY_GROWTH, NONFINITE, SETTLED, SINGULAR
from limbsim.physics.terms import JOINT_TERMS, by_name
from limbsim.physics.terms import coupled as coupled_term
from limbsim.physics.terms.muscle import MUSCLE_ROW, STIM_ROW
from limbsim.sim import solvers
from limbsim.sim.result import Result, build_columns

_log = logging.getLogger("limbsim")

_STATUS = {0: "completed", SETTLED: "settled", NONFINITE: "diverged", ENERGY_GROWTH: "diverged",
           SINGULAR: "singular"}


def kernel_model(chain: Chain, *, joint_terms: Mapping[str, Mapping[str, Any]] | None = None,
                 coupled: str = "none", coupled_fixed_deg: Mapping[str, float] | None = None,
                 muscles: Sequence[tuple[Muscle, Stimulation | None]] = ()) -> KernelModel:
    """The one conversion of a chain and its force parameters into the compiled model.

    ``joint_terms`` maps a joint term's name (``passive``, ``active``, ``tone``, ...) to a map of
    joint name to that term's parameters (an object the term's ``row`` reads; None: absent);
    ``coupled`` names the coupled passive model with ``coupled_fixed_deg`` the angles of the
    joints the chain lacks; ``muscles`` lists (muscle, stimulation) pairs, each with its own
    channel."""
    J = joint_rows(chain.n)
    for name, per_joint in (joint_terms or {}).items():
        term_rows(by_name(name), J)[:] = term_table(chain, name, per_joint)
    model = model_row()
    term_rows(by_name("coupled"), model)[:] = coupled_term.row(chain.joints, coupled,
                                                                coupled_fixed_deg)
    rows, stims, series = [], [], []
    for muscle, stimulation in muscles:
        if muscle.joint not in chain.joints:
            raise ValueError(f"the muscle spans {muscle.joint!r}, which the {chain.kind} model "
                             f"lacks; joints: {', '.join(chain.joints)}")
        stim = stimulation if stimulation is not None else Stimulation()
        rows.append(muscle.row(chain.joints.index(muscle.joint)))
        stims.append(stim.row())
        series.append((stim.times_s, stim.values))
    return physics_model.kernel_model(
        chain.A, chain.B, chain.Gs, chain.Gk, chain.sigma, chain.base_rad, J, model,
        np.array(rows).reshape(-1, MUSCLE_ROW), np.array(stims).reshape(-1, STIM_ROW), series)


def term_table(chain: Chain, term: str, per_joint: Mapping[str, Any] | None) -> np.ndarray:
    """(n, width) rows of joint term ``term`` (SI, its declared columns): ``per_joint`` maps
    joint names to the term's parameters (a parameter set may name joints the chain lacks:
    they are not used); a joint without is at the term's defaults (absent)."""
    t = by_name(term)
    rows = term_rows(t, joint_rows(chain.n)).copy()
    for j, joint in enumerate(chain.joints):
        config = (per_joint or {}).get(joint)
        if config is not None:
            rows[j] = t.row(config)
    return rows


def state_layout(chain: Chain, km: KernelModel, muscle_names: Sequence[str] = ()
                 ) -> StateLayout:
    """The spoken state layout of ``km`` (segment, muscle and joint names)."""
    return StateLayout.of(Structure.of(km), tuple(s.name for s in chain.segments),
                          tuple(muscle_names), chain.joints)


def muscle_list(muscle: Muscle | None = None, stimulation: Stimulation | None = None,
                muscles: Sequence[tuple[Muscle, Stimulation | None]] | None = None
                ) -> list[tuple[Muscle, Stimulation | None]]:
    """The (muscle, stimulation) pairs of the single-muscle keywords or of ``muscles``."""
    if muscle is not None and muscles:
        raise ValueError("give either muscle (with stimulation) or muscles, not both")
    if muscles:
        return list(muscles)
    if stimulation is not None and muscle is None:
        raise ValueError("a stimulation needs a muscle to stimulate")
    return [(muscle, stimulation)] if muscle is not None else []


def simulate(chain: Chain, *, initial_deg: Mapping[str, float] | None = None,
             initial_vel_deg_s: Mapping[str, float] | None = None,
             passive: Mapping[str, Any] | None = None, active: Mapping[str, Any] | None = None,
             joint_terms: Mapping[str, Mapping[str, Any]] | None = None, coupled: str = "none",
             coupled_fixed_deg: Mapping[str, float] | None = None,
             solver: str = "rk4", dt: float = 1e-3, duration: float = 5.0, save_every: int = 1,
             settle_velocity_deg_s: float | None = None, settle_time_s: float = 0.5,
             energy_check: bool = True, rtol: float = 1e-9, atol: float = 1e-11,
             muscle: Muscle | None = None, stimulation: Stimulation | None = None,
             muscles: Sequence[tuple[Muscle, Stimulation | None]] | None = None,
             time_budget_s: float | None = None,
             cancel: threading.Event | None = None, scenario: Any = None,
             raise_on_divergence: bool = True) -> Result:
    """Simulate ``chain`` and return a :class:`Result` with every signal.

    Angles are clinical joint angles in degrees at this edge (missing joints start at 0).
    ``passive`` and ``active`` map joint names to those terms' parameters, ``joint_terms`` any
    joint term's (see :func:`kernel_model`); ``muscle`` with ``stimulation`` is one muscle,
    ``muscles`` a list of (muscle, stimulation) channels (each starts at its own
    ``initial_activation``).
    A run that diverges raises :class:`~limbsim.errors.SimulationError` whose ``result`` holds
    everything up to the last good state (unless ``raise_on_divergence`` is False)."""
    q0 = [math.radians((initial_deg or {}).get(j, 0.0)) for j in chain.joints]
    qd0 = [math.radians((initial_vel_deg_s or {}).get(j, 0.0)) for j in chain.joints]
    pairs = muscle_list(muscle, stimulation, muscles)
    terms = {"passive": passive or {}, "active": active or {}, **(joint_terms or {})}
    km = kernel_model(chain, joint_terms=terms, coupled=coupled,
                      coupled_fixed_deg=coupled_fixed_deg, muscles=pairs)
    names = tuple(m.name for m, _ in pairs)
    physics_model.check_run(km.joints, chain.joints, solver, dt, km.muscles, names)
    layout = state_layout(chain, km, names)
    x0 = layout.initial(chain.sigma, chain.base_rad, np.array(q0), np.array(qd0),
                        **physics_model.initial_muscle_states(km.muscles, names, np.array(q0),
                                                              np.array(qd0)))
    settle = math.radians(settle_velocity_deg_s) if settle_velocity_deg_s is not None else None

    def columns_of(t: np.ndarray, x: np.ndarray) -> dict[str, np.ndarray]:
        return build_columns(km, chain.joints, names, t, x)

    if _log.isEnabledFor(logging.DEBUG):  # the structure key is built only for -v
        _log.debug("model %s, %s at dt %g s for %g s; kernels cached in %s",
                   Structure.of(km).key(), solver, dt, duration, codegen.cache_root())
    # a first run of this structure compiles the columns' kernels alongside the integrator
    with codegen.compiling_alongside(Structure.of(km), lambda: columns_of(np.zeros(1), x0[None])):
        out = solvers.integrate(km, x0, solver=solver, dt=dt, duration=duration,
                                save_every=save_every, settle_velocity=settle,
                                settle_time=settle_time_s, energy_check=energy_check, rtol=rtol,
                                atol=atol, time_budget_s=time_budget_s, cancel=cancel)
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
        end = round(duration / dt) * dt
        if abs(end - duration) > 1e-9 * duration:  # the steps cannot land on duration_s
            stats["note"] = (f"duration_s = {duration:g} s is not a multiple of dt_s = {dt:g} s: "
                             f"the run ends at t = {end:.6g} s")
    else:  # solve_ivp chooses its own steps; dt only spaces the output
        stats.update(output_interval_s=dt * save_every, rtol=rtol, atol=atol)
    result = Result(columns=columns, status=status, message=message, stats=stats,
                    joints=chain.joints, settle_time_s=out.settle_time_s, scenario=scenario)
    result.extra["model"] = {"kind": chain.kind, "table": chain.table,
                             "mass_kg": chain.subject.mass_kg, "height_m": chain.subject.height_m,
                             "sex": chain.subject.sex, "gravity_m_s2": chain.gravity_m_s2,
                             "thigh_deg": chain.thigh_deg,
                             "measured": [{"name": m.name, **m.given()}
                                          for m in chain.subject.measured]}
    # every integrated state at the last saved sample, by its spoken name (StateLayout)
    result.extra["final_states"] = {e.name: float(out.x[-1, e.offset]) for e in layout.entries}
    saturated = [j for j in chain.joints if f"{j}_active_saturated" in columns
                 and columns[f"{j}_active_saturated"].any()]
    if saturated:
        result.extra["torque_limit_hit"] = {
            j: float(columns[f"{j}_active_saturated"].mean()) for j in saturated}
    if raise_on_divergence and not result.ok:
        raise SimulationError(message, result)
    return result


def run(scenario: Any, overrides: Sequence[str] | Mapping[str, Any] = (), *,
        raise_on_divergence: bool = True, time_budget_s: float | None = None,
        cancel: threading.Event | None = None, **settings: Any) -> Result:
    """Run a scenario: a built-in name (``"knee-pendulum"``), a TOML path or a Scenario.

    ``overrides`` are ``key=value`` strings as for ``limbsim run --set``, or a dict
    ``{"joints.knee.passive.c": 2}``; keywords are the same with ``__`` for the dots
    (``run("knee-pendulum", joints__knee__passive__c=2, simulation__duration_s=3)``).
    ``time_budget_s`` bounds an adaptive integrator's wall time and ``cancel`` stops it (see
    :func:`limbsim.sim.solvers.integrate`)."""
    from limbsim.model.scenario import Scenario, load_scenario, with_overrides

    items: list[Any] = (list(overrides.items()) if isinstance(overrides, Mapping)
                        else list(overrides))
    items += [(key.replace("__", "."), value) for key, value in settings.items()]
    if isinstance(scenario, Scenario):
        sc = with_overrides(scenario, items) if items else scenario
    else:
        sc = load_scenario(str(scenario) if isinstance(scenario, Path) else scenario, items)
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
                    rtol=sim.rtol, atol=sim.atol, scenario=sc, time_budget_s=time_budget_s,
                    cancel=cancel, raise_on_divergence=raise_on_divergence)


def scenario_model(sc: Any) -> tuple[Chain, dict[str, Any]]:
    """The chain of a (chain-model) scenario and its force keywords for :func:`simulate` and
    :class:`limbsim.sim.batch.Batch`: passive, active, the other joint terms' tables
    (``joint_terms``, by the registry), coupled, coupled_fixed_deg and the muscle channels."""
    chain = sc.to_chain()
    coupled = sc.coupled_passive
    forces = {
        "passive": sc.resolved_passive(),
        "active": {name: spec.active for name, spec in sc.joints.items()
                   if spec.active is not None},
        "coupled": sc.coupled_model,
        "coupled_fixed_deg": ({"hip": coupled.hip_deg, "ankle": coupled.ankle_deg}
                              if coupled else None),
        "joint_terms": {t.name: {j: getattr(spec, t.name) for j, spec in sc.joints.items()}
                        for t in JOINT_TERMS if t.name not in ("passive", "active")},
        "muscles": sc.muscle_channels(),
    }
    return chain, forces


def simulate_spherical(model: SphericalKnee, *, theta_deg: float, phi_deg: float = 0.0,
                       theta_vel_deg_s: float = 0.0, phi_vel_deg_s: float = 0.0,
                       spin_deg_s: float = 0.0, passive: Mapping[str, Any] | None = None,
                       dt: float = 1e-3, duration: float = 5.0, save_every: int = 1,
                       scenario: Any = None, raise_on_divergence: bool = True) -> Result:
    """Swing the two-angle knee (:class:`~limbsim.model.chain.SphericalKnee`) with RK4.

    ``passive`` maps ``theta`` and ``phi`` to passive parameter sets
    (:class:`limbsim.model.passive_sets.PassiveParams`): the damping c of each and the cone limit
    k3, k4, phi2 of theta (:mod:`limbsim.physics.spherical`). Columns: theta and phi (deg, deg/s;
    theta from 0 to 180 deg, phi continuous, jumping by 180 deg where the shank crosses the
    vertical), the rigid shank's ``spin_deg_s`` about its own axis, the energies, and the vertical
    angular momentum (``azimuthal_momentum_kg_m2_s``), which is conserved without damping."""
    import time

    from limbsim.physics import spherical
    from limbsim.physics.terms.passive import config_row

    problem = spherical_passive_problem(passive or {}, model.rigid)
    if problem is not None:
        where, value, allowed, hint = problem
        raise InputError(f"passive.{where}", value, allowed, hint)
    if phi_vel_deg_s != 0.0 and theta_deg % 180.0 == 0.0:
        raise InputError("phi_vel_deg_s", phi_vel_deg_s, "0 on the vertical (theta_deg 0 or 180)",
                         "the azimuth has no rate there (spin_deg_s turns the shank about its axis)")
    if spin_deg_s != 0.0 and not model.rigid:
        raise InputError("spin_deg_s", spin_deg_s, "0 for the course's equations",
                         "they have no rotation about the shank's axis")
    rows = {j: config_row(p) for j, p in (passive or {}).items() if p is not None}
    th_row, ph_row = rows.get("theta"), rows.get("phi")
    p = model.parameters(c_theta=th_row[0] if th_row else 0.0, c_phi=ph_row[0] if ph_row else 0.0,
                         k3=th_row[3] if th_row else 0.0, k4=th_row[4] if th_row else 0.0,
                         theta2_rad=th_row[6] if th_row else math.pi)
    th0, ph0, thd0, phd0, spin0 = np.radians([theta_deg, phi_deg, theta_vel_deg_s, phi_vel_deg_s,
                                              spin_deg_s])
    if model.rigid:
        if th0 < 0.0:  # the same axis as (-theta, phi + pi), where the report starts
            th0, ph0, thd0 = -th0, ph0 + math.pi, -thd0
        x0 = spherical.rigid_state(th0, ph0, thd0, phd0, spin0)
    else:
        x0 = np.array([th0, ph0, thd0, phd0, 0.0])
    nsteps = int(round(duration / dt))
    out = np.empty((nsteps // save_every + 2, x0.size))
    phi_out = np.empty(nsteps // save_every + 2)
    start = time.perf_counter()
    status, nsaved, k = solvers.integrate_spherical(model.rigid, p, x0, ph0, dt, nsteps, save_every,
                                                    out, phi_out)
    wall = time.perf_counter() - start
    X, phi = out[:nsaved], phi_out[:nsaved]
    steps = np.arange(nsaved) * save_every
    steps[-1] = min(steps[-1], k)
    t = steps * dt
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged tail is reported below
        if model.rigid:
            v = spherical.rigid_columns(X, phi, p)
            th, thd, phd = v["theta"], v["thd"], v["phd"]
            kin, pot, momentum = v["kinetic"], v["potential"], v["momentum"]
        else:
            th, thd, phd = X[:, 0], X[:, 2], X[:, 3]
            kin = model.kinetic_energy(th, (thd, phd))
            pot = model.potential_energy(th)
            momentum = model.J * np.sin(th) ** 2 * phd
            flip = th < 0.0  # a planar swing through the vertical: the same shank at phi + 180
            th, thd, phi = np.where(flip, -th, th), np.where(flip, -thd, thd), phi + np.pi * flip
        elastic = spherical.cone_energy(p, th) if p[spherical.K3_] else np.zeros_like(t)
        dissipated = X[:, -1]
        columns = {"time_s": t, "theta_deg": np.degrees(th), "theta_vel_deg_s": np.degrees(thd),
                   "phi_deg": np.degrees(phi), "phi_vel_deg_s": np.degrees(phd)}
        if model.rigid:
            columns["spin_deg_s"] = np.degrees(v["spin"])
        columns |= {"kinetic_energy_j": kin, "potential_energy_j": pot}
        if p[spherical.K3_]:
            columns["elastic_energy_j"] = elastic
        columns |= {"dissipated_energy_j": dissipated,
                    "total_energy_j": kin + pot + elastic + dissipated,
                    "azimuthal_momentum_kg_m2_s": momentum}
    state = _STATUS[int(status)]
    message = solvers._MESSAGES[int(status)]
    if state != "completed":
        if not model.rigid and int(status) == SINGULAR:
            message = ("stopped near the vertical: the course's M = diag(D, J sin^2 theta) is "
                       "singular at theta = 0 and its azimuth turned faster than the step can follow")
        message = (f"{message} after t = {t[-1]:.6g} s: theta {columns['theta_deg'][-1]:.6g} deg, "
                   f"phi speed {columns['phi_vel_deg_s'][-1]:.6g} deg/s. The result up to that "
                   "point is kept.")
        if not model.rigid:
            message += (" The rigid shank of any other table (subject.segments, e.g. winter) "
                        "swings through the vertical.")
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
    model = sc.to_model()
    ini = sc.initial
    sim = sc.simulation
    if sim.integrator != "rk4":
        raise InputError("simulation.integrator", sim.integrator, "rk4 for knee-spherical")
    return simulate_spherical(model, theta_deg=ini["theta_deg"], phi_deg=ini["phi_deg"],
                              theta_vel_deg_s=ini["theta_vel_deg_s"],
                              phi_vel_deg_s=ini["phi_vel_deg_s"], spin_deg_s=ini["spin_deg_s"],
                              passive=sc.resolved_passive(), dt=sim.dt_s,
                              duration=sim.duration_s, save_every=sim.save_every, scenario=sc,
                              raise_on_divergence=raise_on_divergence)
