"""Many variants of one model in one call, on every core: the batch path of the same kernels.

A :class:`Batch` is built from a base scenario (or chain and force parameters). Each variant may
change the subject (body mass and height), the initial state, any parameter of any joint term
(passive, PD, tone, ...), every muscle's parameters and stimulation, and its stimulus series.
Each variant is integrated by :func:`limbsim.physics.kernels.integrate_fixed` itself (one kernel
family, no second implementation), on every core (slices of variants on threads: the kernels
release the GIL), in chunks so that memory stays bounded whatever N. The kernels are compiled
for the union of the variants' terms (:class:`limbsim.physics.model.Structure`): a variant
without a term the others have adds an exact zero. Where the structure allows
(``Structure.lanes``: no delayed term, and muscles whose curves, fatigue switch and stimulus
profile are the same in every variant) and there are at least
:data:`limbsim.physics.model.LANES` variants, they run in blocks of
:data:`limbsim.physics.model.LANES` through a right-hand side vectorized across them (4 doubles
a vector on AVX2, 8 on AVX-512: a knee-pendulum step costs about a quarter of a single run's per
core on either), compiled for the muscles' kinds (``Structure.of(..., lanes=True)``); they agree
with single runs to a few ulp (LLVM fuses multiply-adds differently in vector code), and a
variant that stops early is rerun by the single-run kernel, so its status and states are exactly
a single run's.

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
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from limbsim.model.chain import Chain
from limbsim.physics import codegen, generator
from limbsim.physics.model import (
    LANES,
    KernelModel,
    StateLayout,
    Structure,
    check_run,
    initial_muscle_states,
    joint_column,
)
from limbsim.physics.status import RERUN
from limbsim.physics.terms.muscle import S_KIND, STIM_CSV, STIM_SERIES
from limbsim.sim import solvers
from limbsim.sim.simulation import _STATUS, kernel_model, muscle_list, state_layout

#: Variants per chunk: bounds memory (a chunk's trajectories) whatever N.
CHUNK = 65_536


def batch_torques(km: KernelModel, t: np.ndarray, states: np.ndarray, fa: np.ndarray,
                  fg: np.ndarray, J: np.ndarray, MU: np.ndarray | None = None,
                  ST: np.ndarray | None = None,
                  SS: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Joint moments of G variants' saved states (G, S, state), N m, by term.

    ``km`` is the base kernel model, ``fa`` = m h^2 and ``fg`` = m h the variants' subject
    factors, ``J`` their joint tables (G, n, width), ``MU`` and ``ST`` their muscle and
    stimulation tables (G, m, row; the base's when omitted), ``SS`` their stimulus series'
    values (G, m, points; the base's when omitted). Every moment is the kernel's own signal
    (:func:`limbsim.physics.kernels.joint_signals`), so these equal the single runs' columns.
    Returns ``gravity`` and each present term's moment summed over its parts (``passive`` =
    elastic + damping), each (G, S, n), keyed by the term's name."""
    J = np.ascontiguousarray(J)
    G = states.shape[0]
    MU = np.ascontiguousarray(np.repeat(km.muscles[None], G, axis=0) if MU is None else MU)
    ST = np.ascontiguousarray(np.repeat(km.stimulation[None], G, axis=0) if ST is None else ST)
    SS = np.ascontiguousarray(km.series_s[None] if SS is None else SS)
    shared = SS.shape[0] == 1
    structure = Structure.of(km, J, MU)
    spec = generator.signal_columns(structure)
    out = np.empty((states.shape[0], states.shape[1], len(spec)))
    signals_chunk = codegen.kernels(structure).signals_chunk
    fa, fg = np.ascontiguousarray(fa, dtype=float), np.ascontiguousarray(fg, dtype=float)
    t, states = np.ascontiguousarray(t), np.ascontiguousarray(states)
    on_threads(lambda a, b: signals_chunk(km, fa[a:b], fg[a:b], J[a:b], MU[a:b], ST[a:b],
                                          SS if shared else SS[a:b], t, states[a:b], out[a:b]),
               0, states.shape[0], os.cpu_count() or 1)
    n = km.Gs.shape[0]
    torques: dict[str, np.ndarray] = {}
    for i, c in enumerate(spec):
        if c.scope != "joint" or not c.name.endswith("_torque_n_m") or c.name == "net_torque_n_m":
            continue
        name = c.term or c.name.removesuffix("_torque_n_m")  # the mechanics' gravity
        total = torques.setdefault(name, np.zeros(states.shape[:2] + (n,)))
        total[:, :, c.at] += out[:, :, i]
    return torques


@dataclass
class BatchResult:
    """States of N variants.

    Attributes
    ----------
    t
        Saved times, s (shared by all variants).
    states
        (N, len(t), state) in the order of ``layout``; a variant that stopped early repeats its
        last state.
    status
        (N,) status names (``completed``, ``diverged``, ``singular``).
    steps
        (N,) steps taken.
    joints, sigma, base_rad, layout
        The states' names and the map from segment to joint angles (:meth:`joint_angles_deg`).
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
    layout: StateLayout

    def joint_angles_deg(self) -> np.ndarray:
        """(N, len(t), n) clinical joint angles, deg."""
        return np.degrees(self.layout.joint_state(self.sigma, self.base_rad, self.states)[0])

    def joint_velocities_deg_s(self) -> np.ndarray:
        """(N, len(t), n) clinical joint velocities, deg/s."""
        return np.degrees(self.layout.joint_state(self.sigma, self.base_rad, self.states)[1])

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
    passive, active, joint_terms, coupled, coupled_fixed_deg, muscle, stimulation, muscles
        The base force parameters, as for :func:`limbsim.sim.simulation.simulate`.
    """

    def __init__(self, chain: Chain, *, passive: Mapping[str, Any] | None = None,
                 active: Mapping[str, Any] | None = None,
                 joint_terms: Mapping[str, Mapping[str, Any]] | None = None,
                 coupled: str = "none", coupled_fixed_deg: Mapping[str, float] | None = None,
                 muscle: Any = None, stimulation: Any = None,
                 muscles: Sequence[tuple[Any, Any]] | None = None) -> None:
        self.chain = chain
        pairs = muscle_list(muscle, stimulation, muscles)
        self.muscle_names = tuple(m.name for m, _ in pairs)
        self.km = kernel_model(chain, joint_terms={"passive": passive or {},
                                                   "active": active or {}, **(joint_terms or {})},
                               coupled=coupled, coupled_fixed_deg=coupled_fixed_deg,
                               muscles=pairs)
        self.layout = state_layout(chain, self.km, self.muscle_names)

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
            joint_terms: Mapping[tuple[str, str, str], Any] | None = None,
            muscle: Mapping[Any, Any] | np.ndarray | None = None,
            stimulation: Mapping[Any, Any] | np.ndarray | None = None,
            series: Mapping[int, Any] | None = None,
            solver: str = "rk4", dt: float = 1e-3, duration: float = 1.0,
            keep: str = "final", save_every: int = 1, energy_check: bool = True,
            workers: int | None = None) -> BatchResult:
        """Integrate ``n_variants`` variants.

        Each keyword maps to a scalar (all variants) or an array of length ``n_variants``:
        ``mass_kg``, ``height_m`` (subject; the base chain's when omitted), ``initial_deg`` and
        ``initial_vel_deg_s`` by joint, ``passive`` by (joint, field) with fields c, k1..k4
        (SI, exponents per rad) and phi1, phi2 (rad), ``active`` by (joint, field) with fields
        kp, kd, offset, amplitude (rad), omega (rad/s), phase (rad), limit (N m),
        ``joint_terms`` by (term, joint, field) for any joint term (its ``params``), ``muscle``
        by column of the first muscle's row (``M_*`` of :mod:`limbsim.physics.terms.muscle`) or
        by (muscle, column), or the variants' whole muscle tables (n_variants, m, MUSCLE_ROW),
        ``stimulation`` likewise for the stimulation rows (``S_*``; a column that selects a
        profile is the structure's, so it must be the same in every variant for the lanes),
        ``series`` by muscle number: the values of a ``csv`` stimulation's series,
        (n_variants, points) at the base series' times (a piecewise-linear stimulus per variant;
        the lanes read each lane's own). ``keep``: ``"final"`` or ``"every"`` (every
        ``save_every``-th step). ``workers``: threads (default: all cores).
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
        J = np.repeat(self.km.joints[None], N, axis=0)
        fields = {("passive", j, f): v for (j, f), v in (passive or {}).items()}
        fields |= {("active", j, f): v for (j, f), v in (active or {}).items()}
        for (term, joint, field), value in (fields | dict(joint_terms or {})).items():
            J[:, chain.joints.index(joint), joint_column(term, field)] = _per_variant(value, N, 0)
        MU = _channel_rows(muscle, self.km.muscles, N, "muscle")
        ST = _channel_rows(stimulation, self.km.stimulation, N, "stimulation")
        SS = self._series(series, N, ST)
        check_run(J, chain.joints, solver, dt, MU, self.muscle_names)
        # the lanes' structure fixes what the single runs choose at run time (muscle curves);
        # the single-run kernel (fewer variants, no lanes form, reruns) is the single runs' own
        scalar = Structure.of(self.km, J, MU, ST)
        lane = Structure.of(self.km, J, MU, ST, lanes=True) if N >= LANES else scalar
        lanes = lane.lanes and N >= LANES
        structure = lane if lanes else scalar
        layout = StateLayout.of(structure, tuple(s.name for s in chain.segments),
                                self.muscle_names, chain.joints)
        n = len(chain.joints)
        X0 = layout.initial(chain.sigma, chain.base_rad, q0.reshape(N, n), qd0.reshape(N, n),
                            **initial_muscle_states(MU, self.muscle_names, q0.reshape(N, n),
                                                    qd0.reshape(N, n)))
        # every `every`-th state and the last one reached (a run stopped early saves no more)
        t_steps = saved_steps(nsteps, every)
        nsave = t_steps.size
        states = np.empty((N, nsave, layout.size))
        status = np.empty(N, dtype=np.int64)
        steps = np.empty(N, dtype=np.int64)
        compiled = codegen.kernels(structure, solver)
        # the same integration, vectorized across variants where the structure allows it and
        # there are enough of them (a block of fewer would mostly compute padding, on one core)
        run_chunk = compiled.run_chunk_lanes if lanes else compiled.run_chunk
        threads = workers or os.cpu_count() or 1
        energy_frac = solvers.ENERGY_GROWTH_TOL if energy_check else 0.0

        def advance(lo: int, hi: int) -> None:
            run_chunk(self.km, sm[lo:hi], sh[lo:hi], X0[lo:hi], J[lo:hi], MU[lo:hi], ST[lo:hi],
                      SS if SS.shape[0] == 1 else SS[lo:hi], 0.0, dt, nsteps, every,
                      energy_frac, states[lo:hi], status[lo:hi], steps[lo:hi])
            again = lo + np.flatnonzero(status[lo:hi] == RERUN)  # lanes that stopped early
            if again.size:  # their variants by the single-run kernel: exactly a single run
                single = codegen.kernels(scalar, solver).run_chunk
                out = np.empty((again.size,) + states.shape[1:])
                code, taken = np.empty(again.size, np.int64), np.empty(again.size, np.int64)
                with codegen.compile_notice(scalar, solver, single):
                    single(self.km, sm[again], sh[again], X0[again], J[again], MU[again],
                           ST[again], SS if SS.shape[0] == 1 else SS[again], 0.0, dt, nsteps,
                           every, energy_frac, out, code, taken)
                states[again], status[again], steps[again] = out, code, taken

        start = time.perf_counter()
        for lo in range(0, N, CHUNK):
            hi = min(N, lo + CHUNK)
            # the first chunk compiles the kernel, or loads it from the cache
            with codegen.compile_notice(structure, solver, run_chunk):
                on_threads(advance, lo, hi, threads, LANES if lanes else 1)
        wall = time.perf_counter() - start
        names = np.array([_STATUS[int(s)] for s in status])
        return BatchResult(t=t_steps * dt, states=states, status=names, steps=steps,
                           joints=chain.joints, sigma=np.asarray(chain.sigma),
                           base_rad=float(chain.base_rad), wall_time_s=wall, layout=layout)


    def _series(self, series: Mapping[int, Any] | None, N: int, ST: np.ndarray) -> np.ndarray:
        """The variants' stimulus series' values (G, m, points): the base's (G = 1), or with
        ``series`` each variant's own (G = N; every csv stimulation then reads its lane's own
        series in the lanes, ``STIM_SERIES``; ``ST`` is updated in place)."""
        base = self.km.series_s[None]
        if not series:
            return np.ascontiguousarray(base)
        SS = np.repeat(base, N, axis=0)
        for k, values in series.items():
            if not 0 <= int(k) < ST.shape[1]:
                raise ValueError(f"series: muscle {k} does not exist; the model has "
                                 f"{ST.shape[1]} muscle(s)")
            name = self.muscle_names[k]
            if not np.all(ST[:, k, S_KIND] == STIM_CSV):
                raise ValueError(f"series: muscle {k} ({name}) has no csv stimulation; a series "
                                 "gives a csv profile's values per variant, at its times")
            points = int(np.count_nonzero(np.diff(self.km.series_t[k]) > 0)) + 1
            arr = np.asarray(values, dtype=float)
            arr = np.broadcast_to(arr, (N, points)) if arr.ndim == 1 else arr
            if arr.shape != (N, points):
                raise ValueError(f"series[{k}] ({name}): values of shape (variants, points) = "
                                 f"({N}, {points}) expected, got {arr.shape}")
            if not np.all(np.isfinite(arr)) or arr.min() < 0.0 or arr.max() > 1.0:
                bad = float(arr[~(np.isfinite(arr) & (arr >= 0.0) & (arr <= 1.0))].flat[0])
                raise ValueError(f"series[{k}] ({name}): stimulus values must be finite and "
                                 f"within 0..1, got {bad!r}")
            SS[:, k, :points], SS[:, k, points:] = arr, arr[:, -1:]
        ST[:, :, S_KIND] = np.where(ST[:, :, S_KIND] == STIM_CSV, STIM_SERIES, ST[:, :, S_KIND])
        return SS


def on_threads(call: Callable[[int, int], None], lo: int, hi: int, threads: int,
               align: int = 1) -> None:
    """``call(a, b)`` on ``threads`` threads for slices [a, b) that cover [lo, hi) in near-equal
    parts, their bounds ``align`` apart (whole blocks of lanes). The batch kernels release the
    GIL, so the slices run on as many cores."""
    blocks = -(-(hi - lo) // align)
    parts = max(1, min(threads, blocks))
    edges = [min(hi, lo + (blocks * k // parts) * align) for k in range(parts + 1)]
    pieces = [(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]
    if len(pieces) <= 1:
        for a, b in pieces:
            call(a, b)
        return
    with ThreadPoolExecutor(len(pieces)) as pool:
        for future in [pool.submit(call, a, b) for a, b in pieces]:
            future.result()


def saved_steps(nsteps: int, every: int) -> np.ndarray:
    """The steps a batch keeps of a run of ``nsteps``: every ``every``-th from 0, and the last
    one where it falls between them."""
    return np.minimum(np.arange(nsteps // every + 1 + (1 if nsteps % every else 0)) * every,
                      nsteps)


def _channel_rows(value: Any, base: np.ndarray, n: int, name: str) -> np.ndarray:
    """The n variants' muscle or stimulation tables (n, m, width) from the base's rows (m,
    width): unchanged; with a mapping, by column of the first muscle (``M_*`` or ``S_*``) or by
    (muscle, column), each a scalar or n values; or given whole as an (n, m, width) array."""
    rows = np.repeat(base[None], n, axis=0)
    if value is None:
        return rows
    if isinstance(value, np.ndarray):
        if value.shape != rows.shape:
            raise ValueError(f"{name}: tables of shape {rows.shape} expected, got {value.shape}")
        return np.array(value, dtype=float)  # a copy: the series may mark its profiles
    if value and not rows.shape[1]:
        raise ValueError(f"{name}: the batch's model has no muscle")
    for key, v in value.items():
        k, column = key if isinstance(key, tuple) else (0, key)
        rows[:, k, column] = _per_variant(v, n, 0)
    return rows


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


__all__ = ["Batch", "BatchResult", "CHUNK", "saved_steps"]
