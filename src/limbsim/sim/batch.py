"""Many variants of one model in one call, on every core: the batch path of the same kernels.

A :class:`Batch` is built from a base scenario (or chain and force parameters). Each variant may
change the subject (body mass and height), the initial state, any passive or PD parameter, the
muscle and the stimulation. Each variant is integrated by
:func:`limbsim.physics.kernels.integrate_fixed` itself (one kernel family, no second implementation), in
parallel over variants with ``numba.prange``, in chunks so that memory stays bounded whatever N.
The kernels are compiled for the union of the variants' terms (:class:`limbsim.physics.rhs.Structure`):
a variant without a term the others have adds an exact zero. Where the structure allows
(no muscle: ``Structure.lanes``) and there are at least
:data:`limbsim.physics.rhs.LANES` variants, they run in blocks of
:data:`limbsim.physics.rhs.LANES` through a right-hand side vectorized across them (AVX-512 here, 5x
the throughput of one variant at a time); they agree with single runs to a few ulp (LLVM fuses
multiply-adds differently in vector code), and a variant that stops early is rerun by the
single-run kernel, so its status and states are exactly a single run's.

Subject scaling. Every anthropometric table of limbsim is linear in body mass (segment masses)
and height (lengths, COM positions), so the chain constants scale exactly:

    A, B ~ mass * height^2,    Gs, Gk ~ mass * height

A variant's subject is therefore a pair of factors (mass / base mass, height / base height) on
the base chain's constants, not a new chain (tested against building the chain directly).

What is kept (``keep``): ``"final"`` (the last state of every variant), ``"every"`` (every
``save_every``-th state, shape (N, samples, state)) or both through :class:`BatchResult`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from limbsim.model.chain import Chain
from limbsim.physics import codegen
from limbsim.physics import rhs as rhs_mod
from limbsim.physics.muscle import MUSCLE_ROW, STIM_ROW
from limbsim.physics.rhs import Structure
from limbsim.sim import solvers
from limbsim.sim.simulation import (
    _STATUS,
    active_rows,
    coupled_rows,
    initial_state,
    kernel_model,
    passive_rows,
)

#: Variants per chunk: bounds memory (a chunk's trajectories) whatever N.
CHUNK = 65_536

_PASSIVE_FIELDS = ("c", "k1", "k2", "k3", "k4", "phi1", "phi2")
_ACTIVE_FIELDS = ("kp", "kd", "offset", "amplitude", "omega", "phase", "limit")


#: Torque terms of :func:`batch_torques`, in its output's first axis.
TORQUE_TERMS = ("passive", "gravity", "active", "coupled", "muscle")


def batch_torques(km: tuple, t: np.ndarray, states: np.ndarray, fa: np.ndarray,
                  fg: np.ndarray, P: np.ndarray, D: np.ndarray) -> dict[str, np.ndarray]:
    """Joint torques of G variants' saved states (G, S, state), N m, by term.

    ``km`` is the base kernel model, ``fa`` = m h^2 and ``fg`` = m h the variants' subject
    factors, ``P`` and ``D`` their passive and PD rows (G, n, 7). Every term is the kernel's
    own (:func:`limbsim.physics.kernels.joint_signals`), so these equal the single runs' columns.
    Returns passive, gravity, and active, coupled, muscle where the model has them, each
    (G, S, n)."""
    P, D = np.ascontiguousarray(P), np.ascontiguousarray(D)
    out = np.empty((len(TORQUE_TERMS), states.shape[0], states.shape[1], km[2].shape[0]))
    structure = Structure.of(km, P, D)
    codegen.kernels(structure).torques_chunk(
        km, np.ascontiguousarray(fa, dtype=float), np.ascontiguousarray(fg, dtype=float), P, D,
        np.ascontiguousarray(t), np.ascontiguousarray(states), out)
    present = {"passive": True, "gravity": True, "active": any(structure.pd),
               "coupled": structure.coupled is not None, "muscle": structure.muscle_joint >= 0}
    return {name: out[i] for i, name in enumerate(TORQUE_TERMS) if present[name]}


@dataclass
class BatchResult:
    """States of N variants.

    Attributes
    ----------
    t
        Saved times, s (shared by all variants).
    states
        (N, len(t), state) in the kernel's layout (see :mod:`limbsim.physics.rhs`); a variant that
        stopped early repeats its last state.
    status
        (N,) status names (``completed``, ``diverged``, ``singular``).
    steps
        (N,) steps taken.
    joints, sigma, base_rad
        To turn segment angles into joint angles (:meth:`joint_angles_deg`).
    wall_time_s
        Integration time of the whole batch.
    """

    t: np.ndarray
    states: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    joints: tuple[str, ...]
    sigma: np.ndarray
    base_rad: float
    wall_time_s: float

    def joint_angles_deg(self) -> np.ndarray:
        """(N, len(t), n) clinical joint angles, deg."""
        n = len(self.joints)
        theta = self.states[:, :, :n]
        prev = np.concatenate([np.full(theta.shape[:2] + (1,), self.base_rad), theta[:, :, :-1]],
                              axis=2)
        return np.degrees(self.sigma * (theta - prev))

    def joint_velocities_deg_s(self) -> np.ndarray:
        """(N, len(t), n) clinical joint velocities, deg/s."""
        n = len(self.joints)
        thd = self.states[:, :, n:2 * n]
        prev = np.concatenate([np.zeros(thd.shape[:2] + (1,)), thd[:, :, :-1]], axis=2)
        return np.degrees(self.sigma * (thd - prev))

    def final_deg(self) -> dict[str, np.ndarray]:
        """Final joint angles by joint name, deg."""
        q = self.joint_angles_deg()[:, -1, :]
        return {j: q[:, i] for i, j in enumerate(self.joints)}


class Batch:
    """Variants of one chain with its force parameters; see the module docstring.

    Parameters
    ----------
    chain
        The base model; variants scale it by subject.
    passive, active, coupled, coupled_fixed_deg, muscle, stimulation
        The base force parameters, as for :func:`limbsim.sim.simulation.simulate`.
    """

    def __init__(self, chain: Chain, *, passive: Mapping[str, Any] | None = None,
                 active: Mapping[str, Any] | None = None, coupled: str = "none",
                 coupled_fixed_deg: Mapping[str, float] | None = None, muscle: Any = None,
                 stimulation: Any = None) -> None:
        self.chain = chain
        self.P = passive_rows(chain, passive)
        self.D = active_rows(chain, active)
        self.km = kernel_model(chain, self.P, self.D,
                               coupled_rows(chain, coupled, coupled_fixed_deg), muscle,
                               stimulation)
        self.nx = 2 * chain.n + rhs_mod.N_MUSCLE + rhs_mod.N_QUAD

    @classmethod
    def from_scenario(cls, scenario: Any) -> Batch:
        """The batch of a scenario (name, path or Scenario); its [simulation] is not used."""
        from limbsim.model.scenario import Scenario, load_scenario
        from limbsim.sim.simulation import scenario_model

        sc = scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))
        chain, forces = scenario_model(sc)
        b = cls(chain, **forces)
        b.scenario_initial = (sc.initial_angles_deg(), sc.initial_velocities_deg_s())
        return b

    scenario_initial: tuple[dict[str, float], dict[str, float]] | None = None

    def run(self, n_variants: int, *, mass_kg: Sequence[float] | np.ndarray | None = None,
            height_m: Sequence[float] | np.ndarray | None = None,
            initial_deg: Mapping[str, Any] | None = None,
            initial_vel_deg_s: Mapping[str, Any] | None = None,
            passive: Mapping[tuple[str, str], Any] | None = None,
            active: Mapping[tuple[str, str], Any] | None = None,
            muscle: Mapping[int, Any] | None = None,
            solver: str = "rk4", dt: float = 1e-3, duration: float = 1.0,
            keep: str = "final", save_every: int = 1, energy_check: bool = True,
            workers: int | None = None) -> BatchResult:
        """Integrate ``n_variants`` variants.

        Each keyword maps to a scalar (all variants) or an array of length ``n_variants``:
        ``mass_kg``, ``height_m`` (subject; the base chain's when omitted), ``initial_deg`` and
        ``initial_vel_deg_s`` by joint, ``passive`` by (joint, field) with fields c, k1..k4
        (SI, exponents per rad) and phi1, phi2 (rad), ``active`` by (joint, field) with fields
        kp, kd, offset, amplitude (rad), omega (rad/s), phase (rad), limit (N m), ``muscle`` by
        index of :mod:`limbsim.physics.muscle`'s M_* layout. ``keep``: ``"final"`` or ``"every"``
        (every ``save_every``-th step). ``workers``: threads (default: all cores).
        """
        if solver not in solvers.FIXED_STEP:
            raise ValueError(f"solver {solver!r}: batch runs use a fixed-step solver, "
                             f"{' or '.join(solvers.FIXED_STEP)}")
        if keep not in ("final", "every"):
            raise ValueError("keep must be 'final' or 'every'")
        N = int(n_variants)
        chain = self.chain
        nsteps = int(round(duration / dt))
        every = nsteps if keep == "final" else int(save_every)
        sm = _per_variant(mass_kg, N, chain.subject.mass_kg) / chain.subject.mass_kg
        sh = _per_variant(height_m, N, chain.subject.height_m) / chain.subject.height_m
        ini_q, ini_qd = self.scenario_initial or ({}, {})
        q0 = np.column_stack([np.radians(_per_variant((initial_deg or {}).get(j), N,
                                                      ini_q.get(j, 0.0))) for j in chain.joints])
        qd0 = np.column_stack([np.radians(_per_variant((initial_vel_deg_s or {}).get(j), N,
                                                       ini_qd.get(j, 0.0)))
                               for j in chain.joints])
        P = np.repeat(self.P[None], N, axis=0)
        for (joint, field), value in (passive or {}).items():
            P[:, chain.joints.index(joint), _PASSIVE_FIELDS.index(field)] = _per_variant(value, N, 0)
        D = np.repeat(self.D[None], N, axis=0)
        for (joint, field), value in (active or {}).items():
            D[:, chain.joints.index(joint), _ACTIVE_FIELDS.index(field)] = _per_variant(value, N, 0)
        MU = np.repeat(np.asarray(self.km[10])[None], N, axis=0)
        for index, value in (muscle or {}).items():
            MU[:, index] = _per_variant(value, N, 0)
        ST = np.repeat(np.asarray(self.km[11])[None], N, axis=0)
        assert MU.shape[1] == MUSCLE_ROW and ST.shape[1] == STIM_ROW
        X0 = np.empty((N, self.nx))
        for v in range(N):
            X0[v] = initial_state(chain, q0[v], qd0[v])
        # every `every`-th state and the last one reached (a run stopped early saves no more)
        nsave = nsteps // every + 1 + (1 if nsteps % every else 0)
        states = np.empty((N, nsave, self.nx))
        status = np.empty(N, dtype=np.int64)
        steps = np.empty(N, dtype=np.int64)
        structure = Structure.of(self.km, P, D, MU)
        compiled = codegen.kernels(structure, solver)
        # the same integration, vectorized across variants where the structure allows it and
        # there are enough of them (a block of fewer would mostly compute padding, on one core)
        lanes = structure.lanes and N >= rhs_mod.LANES
        run_chunk = compiled.run_chunk_lanes if lanes else compiled.run_chunk
        threads = workers or os.cpu_count() or 1
        old = numba.get_num_threads()
        max_threads = int(getattr(numba.config, "NUMBA_NUM_THREADS"))  # noqa: B009 (not in stubs)
        numba.set_num_threads(min(threads, max_threads))
        start = time.perf_counter()
        try:
            for lo in range(0, N, CHUNK):
                hi = min(N, lo + CHUNK)
                run_chunk(self.km, sm[lo:hi], sh[lo:hi], X0[lo:hi], P[lo:hi], D[lo:hi],
                          MU[lo:hi], ST[lo:hi], 0.0, dt, nsteps, every,
                          solvers.ENERGY_GROWTH_TOL if energy_check else 0.0, states[lo:hi],
                          status[lo:hi], steps[lo:hi])
        finally:
            numba.set_num_threads(old)
        wall = time.perf_counter() - start
        t_steps = np.minimum(np.arange(nsave) * every, nsteps)
        names = np.array([_STATUS[int(s)] for s in status])
        return BatchResult(t=t_steps * dt, states=states, status=names, steps=steps,
                           joints=chain.joints, sigma=np.asarray(chain.sigma),
                           base_rad=float(chain.base_rad), wall_time_s=wall)


def _per_variant(value: Any, n: int, default: float) -> np.ndarray:
    """``value`` as a float array of length n (a scalar or None is broadcast)."""
    if value is None:
        return np.full(n, float(default))
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"a per-variant array must have length {n}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("per-variant values must be finite")
    return arr


__all__ = ["Batch", "BatchResult", "CHUNK"]
