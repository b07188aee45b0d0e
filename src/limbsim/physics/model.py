"""The compiled model as named data: :class:`KernelModel`, its :class:`Structure` and
:class:`StateLayout`.

``KernelModel`` is what every compiled kernel takes: a module-level ``NamedTuple`` (numba types
it field by field and caches functions that take it), whose fields say what they hold. The
parameters of the force terms (:mod:`limbsim.physics.terms`) are tables with named columns:
``joints`` holds one row per joint with every joint term's columns side by side
(:func:`joint_column` gives a column by term and name), ``model`` the whole-model terms'
columns, ``muscles`` and ``stimulation`` one row per muscle (columns ``M_*`` and ``S_*`` of
:mod:`limbsim.physics.terms.muscle`).

``Structure`` is what the generated code is specialized on: the number of segments and each
present term's key (which joints have it, which joint each muscle spans). Parameter values stay
run-time data, so one compiled kernel serves every subject and parameter variant of a batch.

``StateLayout`` lists every integrated state by spoken name, unit and offset: the mechanics
(absolute segment angles and their rates), then each term's own states, then the energy-account
states of the terms that have one. Nothing outside it does offset arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from limbsim.errors import InputError
from limbsim.physics.terms import JOINT_TERMS, MODEL_TERMS, TERMS, Term
from limbsim.physics.terms import muscle as muscle_term
from limbsim.physics.terms.muscle import M_A0, M_JOINT, M_LTS, M_TENDON_KIND, MUSCLE_ROW, STIM_ROW


class KernelModel(NamedTuple):
    """The arrays the compiled kernels take (SI units; see :mod:`limbsim.physics.dynamics`)."""

    #: (n, n) mass-matrix constants M_ij = A_ij cos(th_i - th_j) + B_ij sin(th_i - th_j), kg m^2
    A: np.ndarray
    B: np.ndarray
    #: (n,) gravity constants G_i = Gs_i sin(th_i) + Gk_i cos(th_i), N m
    Gs: np.ndarray
    Gk: np.ndarray
    #: (n,) joint signs: q_i = sigma_i (th_i - th_{i-1}), th_{-1} = base
    sigma: np.ndarray
    base: float
    #: (n, JOINT_WIDTH) the joint terms' parameters, columns by :func:`joint_column`
    joints: np.ndarray
    #: (MODEL_WIDTH,) the model terms' parameters, columns by :func:`model_column`
    model: np.ndarray
    #: (m, MUSCLE_ROW) and (m, STIM_ROW): each muscle's parameters and stimulation
    muscles: np.ndarray
    stimulation: np.ndarray
    #: (m, L) each muscle's stimulus time series (csv profile), padded by repeating its last
    #: point (the interpolation holds it there anyway)
    series_t: np.ndarray
    series_s: np.ndarray


class LaneModel(NamedTuple):
    """:class:`KernelModel` for the vectorized batch lanes: entry e (C order) of A, B, Gs, Gk,
    ``joints``, ``muscles`` and ``stimulation`` of lane l at ``e * LANES + l``; sigma, base,
    ``model`` and the stimulus series' times shared, their values too unless they differ per
    variant (then point i of muscle k's series of lane l is ``series_s[k, i * LANES + l]``)."""

    A: np.ndarray
    B: np.ndarray
    Gs: np.ndarray
    Gk: np.ndarray
    sigma: np.ndarray
    base: float
    joints: np.ndarray
    model: np.ndarray
    muscles: np.ndarray
    stimulation: np.ndarray
    #: 1 / every entry of ``muscles`` and ``stimulation`` (the time constants' rates, ...)
    muscles_per: np.ndarray
    stimulation_per: np.ndarray
    series_t: np.ndarray
    series_s: np.ndarray


def _offsets(terms: tuple[Term, ...]) -> dict[str, int]:
    out, at = {}, 0
    for t in terms:
        out[t.name] = at
        at += len(t.params)
    return out


JOINT_OFFSET = _offsets(JOINT_TERMS)
JOINT_WIDTH = sum(len(t.params) for t in JOINT_TERMS)
MODEL_OFFSET = _offsets(MODEL_TERMS)
MODEL_WIDTH = sum(len(t.params) for t in MODEL_TERMS)
#: Lanes of the vectorized batch right-hand side: a multiple of the vector width (8 doubles with
#: AVX-512) times LLVM's interleave factor (4), so every lane loop runs in its vector body.
LANES = 64


def joint_column(term: str, field: str) -> int:
    """Column of parameter ``field`` of joint term ``term`` in ``KernelModel.joints``."""
    t = next((t for t in JOINT_TERMS if t.name == term), None)
    if t is None:
        raise KeyError(f"no joint term {term!r}; joint terms: "
                       f"{', '.join(t.name for t in JOINT_TERMS)}")
    names = [p.name for p in t.params]
    if field not in names:
        raise KeyError(f"{term} has no parameter {field!r}; its parameters: {', '.join(names)}")
    return JOINT_OFFSET[term] + names.index(field)


def joint_rows(n: int) -> np.ndarray:
    """(n, JOINT_WIDTH) joint table with every term at its default (absent)."""
    return np.tile([p.default for t in JOINT_TERMS for p in t.params], (n, 1)).astype(float)


def model_row() -> np.ndarray:
    """(MODEL_WIDTH,) model row with every model term at its default (absent)."""
    return np.array([p.default for t in MODEL_TERMS for p in t.params], dtype=float)


def check_run(joints: np.ndarray, names: tuple[str, ...], solver: str, dt: float,
              muscles: np.ndarray | None = None, muscle_names: tuple[str, ...] = ()) -> None:
    """Let every joint term refuse a run by ``solver`` at step ``dt`` of its rows in the joint
    table (..., n, JOINT_WIDTH) at joints ``names`` (``Term.check_run``: a delayed reflex needs a
    fixed step of at most half its delay), and the muscle term its rows (..., m, MUSCLE_ROW)
    of ``muscle_names`` (an elastic tendon a step its stiffness allows)."""
    J = np.asarray(joints).reshape(-1, len(names), JOINT_WIDTH)
    for term in JOINT_TERMS:
        term.check_run(term_rows(term, J), names, solver, dt)
    if muscle_names:
        rows = np.asarray(muscles).reshape(-1, len(muscle_names), MUSCLE_ROW)
        muscle_term.TERM.check_run(rows, muscle_names, solver, dt)


def term_rows(term: Term, table: np.ndarray) -> np.ndarray:
    """The columns of ``term`` in a joint table (..., n, JOINT_WIDTH) or model row."""
    if term.scope == "joint":
        at = JOINT_OFFSET[term.name]
        return table[..., at:at + len(term.params)]
    at = MODEL_OFFSET[term.name]
    return table[..., at:at + len(term.params)]


def kernel_model(A: np.ndarray, B: np.ndarray, Gs: np.ndarray, Gk: np.ndarray,
                 sigma: np.ndarray, base: float, joints: np.ndarray | None = None,
                 model: np.ndarray | None = None, muscles: np.ndarray | None = None,
                 stimulation: np.ndarray | None = None,
                 series: list[tuple[np.ndarray, np.ndarray]] | None = None) -> KernelModel:
    """A :class:`KernelModel` with contiguous arrays; absent tables are the terms' defaults,
    no muscles. ``series`` holds each muscle's (times, values)."""
    n = int(np.shape(Gs)[0])
    mu = np.zeros((0, MUSCLE_ROW)) if muscles is None else np.atleast_2d(muscles)
    st = np.zeros((mu.shape[0], STIM_ROW)) if stimulation is None else np.atleast_2d(stimulation)
    series = series or [(np.zeros(1), np.zeros(1))] * mu.shape[0]
    length = max([len(t) for t, _ in series] + [1])
    ts, ss = np.zeros((mu.shape[0], length)), np.zeros((mu.shape[0], length))
    for k, (t, s) in enumerate(series):
        ts[k, :len(t)], ts[k, len(t):] = t, t[-1]
        ss[k, :len(s)], ss[k, len(s):] = s, s[-1]
    c = np.ascontiguousarray

    def own(a: np.ndarray) -> np.ndarray:  # a writable copy, as a batch variant's scaled ones
        return np.array(a, dtype=float, order="C")

    # the chain constants writable like a batch variant's (``km.A * fa``): numba compiles per
    # array type, so a single run and a batch then share integrate_fixed and every function
    # under it instead of compiling each twice
    return KernelModel(own(A), own(B), own(Gs), own(Gk), c(sigma, dtype=float), float(base),
                       c(joint_rows(n) if joints is None else joints, dtype=float),
                       c(model_row() if model is None else model, dtype=float),
                       c(mu, dtype=float), c(st, dtype=float), ts, ss)


@dataclass(frozen=True)
class Structure:
    """What a compiled right-hand side is specialized on: ``n`` segments and the key of each
    present term (``Term.present``), in the registry's order."""

    n: int
    terms: tuple[tuple[str, Any], ...]

    def __getitem__(self, name: str) -> Any:
        """The key of term ``name``, None when it is absent."""
        return dict(self.terms).get(name)

    @classmethod
    def of(cls, km: KernelModel, joints: np.ndarray | None = None,
           muscles: np.ndarray | None = None, stimulation: np.ndarray | None = None,
           lanes: bool = False) -> Structure:
        """The structure of ``km``; with a batch's per-variant tables ``joints`` (N, n, width),
        ``muscles`` (N, m, MUSCLE_ROW) and ``stimulation`` (N, m, STIM_ROW) a term is present if
        any variant has it. ``lanes``: each term's key for the vectorized batch lanes
        (``Term.lane_key``)."""
        n = int(km.Gs.shape[0])
        J = np.asarray(km.joints if joints is None else joints).reshape(-1, n, JOINT_WIDTH)
        MU = km.muscles[None] if muscles is None else np.asarray(muscles)
        ST = km.stimulation[None] if stimulation is None else np.asarray(stimulation)
        # each muscle's row followed by its stimulation row (the variants of either)
        N = max(MU.shape[0], ST.shape[0])
        channels = np.concatenate([np.broadcast_to(MU, (N,) + MU.shape[1:]),
                                   np.broadcast_to(ST, (N,) + ST.shape[1:])], axis=-1)
        present = []
        for t in TERMS:
            if t.scope == "joint":
                rows = term_rows(t, J)
            elif t.scope == "model":
                rows = term_rows(t, km.model)
            else:
                rows = channels
            key = t.present(rows) if t.scope != "muscle" or MU.shape[1] else None
            if key and lanes:
                key = t.lane_key(key, rows)
            if key:
                present.append((t.name, key))
        return cls(n, tuple(present))

    @property
    def lanes(self) -> bool:
        """True if the right-hand side has a form vectorized across batch lanes: every present
        term's code of its key has one (``Term.has_lanes``: not a delayed term, whose history is
        per run; muscles by their lane key, with fixed kinds)."""
        return all(t.has_lanes(key) for t, key in self.present())

    def present(self) -> list[tuple[Term, Any]]:
        """(term, key) of the present terms, in the registry's order."""
        keys = dict(self.terms)
        return [(t, keys[t.name]) for t in TERMS if t.name in keys]

    def key(self) -> str:
        """A short name for file names, e.g. ``n1-passive-e0c1``: n segments, then each present
        term's name and tag."""
        return "-".join([f"n{self.n}"] + [f"{t.name}-{t.tag(k)}" for t, k in self.present()])


@dataclass(frozen=True)
class StateEntry:
    """One integrated state: spoken name (also its column and JSON key), unit, offset, initial
    value, and the term it belongs to (None for the mechanics)."""

    name: str
    unit: str
    offset: int
    initial: float
    term: str | None = None
    #: ``mechanics``, ``own`` (a term's state) or ``energy`` (an energy-account state)
    kind: str = "mechanics"


@dataclass(frozen=True)
class StateLayout:
    """Every integrated state of a structure by name and offset.

    Mechanics first: the absolute angle of each segment and its rate (``<segment>_angle_rad``,
    ``<segment>_angular_velocity_rad_s``; the joint angles are derived from them by
    :meth:`joint_state`), then each present term's own states (a muscle's
    ``<muscle>_activation``, ``<muscle>_fitness``, ``<muscle>_pid_integral_rad_s``; a joint's
    ``<joint>_srs_stretch_rad``), then the
    energy-account states (``dissipated_energy_j``, ``active_work_j``, ...)."""

    structure: Structure
    entries: tuple[StateEntry, ...]

    @classmethod
    def of(cls, structure: Structure, segments: tuple[str, ...] | None = None,
           muscles: tuple[str, ...] | None = None,
           joints: tuple[str, ...] | None = None) -> StateLayout:
        """The layout of ``structure``, with segment, muscle and joint names for the spoken
        names (generic ``segment<i>``, ``muscle<k>`` and ``joint<j>`` without)."""
        n = structure.n
        seg = segments or tuple(f"segment{i}" for i in range(n))
        entries = [StateEntry(f"{s}_angle_rad", "rad", i, 0.0) for i, s in enumerate(seg)]
        entries += [StateEntry(f"{s}_angular_velocity_rad_s", "rad/s", n + i, 0.0)
                    for i, s in enumerate(seg)]
        for t, key in structure.present():
            for s in t.states(key):
                name = s.name
                for prefix, names in (("muscle", muscles), ("joint", joints)):
                    if names and name.startswith(prefix):
                        k, rest = name[len(prefix):].split("_", 1)
                        name = f"{names[int(k)]}_{rest}"
                entries.append(StateEntry(name, s.unit, len(entries), s.initial, t.name, "own"))
        for t, _ in structure.present():
            if t.energy is not None:
                entries.append(StateEntry(t.energy[0], "J", len(entries), 0.0, t.name, "energy"))
        return cls(structure, tuple(entries))

    @property
    def size(self) -> int:
        return len(self.entries)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.entries)

    def term_state(self, term: str, k: int) -> int:
        """Offset of the k-th own state of ``term``."""
        return [e for e in self.entries if e.term == term and e.kind == "own"][k].offset

    def energy_state(self, term: str) -> int:
        """Offset of the energy-account state of ``term``."""
        return next(e for e in self.entries if e.term == term and e.kind == "energy").offset

    def energy_states(self) -> list[tuple[str, int, float]]:
        """(column, offset, sign) of every energy-account state."""
        return [(t.energy[0], self.energy_state(t.name), t.energy[1])
                for t, _ in self.structure.present() if t.energy is not None]

    def initial(self, sigma: np.ndarray, base: float, q: np.ndarray, qd: np.ndarray,
                **values: float | np.ndarray) -> np.ndarray:
        """The state at joint angles q and velocities qd (rad, rad/s; (..., n): one state per
        row), every other state at its initial value unless given by name in ``values``."""
        q = np.asarray(q, dtype=float)
        x = np.empty(q.shape[:-1] + (self.size,))
        x[...] = [e.initial for e in self.entries]
        n = self.structure.n
        x[..., :n] = segment_angles(sigma, base, q)
        x[..., n:2 * n] = np.cumsum(np.asarray(sigma) * np.asarray(qd, dtype=float),
                                    axis=-1)  # base fixed
        for name, v in values.items():
            x[..., self.names.index(name)] = v
        return x

    def joint_state(self, sigma: np.ndarray, base: float, states: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Clinical joint angles q_j = sigma_j (theta_j - theta_{j-1}) (theta_{-1} = base) and
        velocities of states (..., size), rad and rad/s, each (..., n)."""
        n = self.structure.n
        return joint_angles(sigma, base, states[..., :n]), joint_angles(sigma, 0.0,
                                                                        states[..., n:2 * n])


def initial_muscle_states(muscles: np.ndarray, names: tuple[str, ...], q: np.ndarray,
                          qd: np.ndarray) -> dict[str, np.ndarray]:
    """Each muscle's initial activation, and with an elastic tendon its tendon force in
    equilibrium at the initial joint angles q and velocities qd (rad, rad/s, (..., n)), by
    state name, from its rows: ``muscles`` is (m, MUSCLE_ROW) for one model or (N, m,
    MUSCLE_ROW) for a batch's variants. Raises :class:`~limbsim.errors.InputError` where no
    tendon force balances the fiber."""
    out = {f"{name}_activation": muscles[..., k, M_A0] for k, name in enumerate(names)}
    rows = np.asarray(muscles, dtype=float)
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    for k, name in enumerate(names):
        if not np.any(rows[..., k, M_TENDON_KIND]):
            continue
        row = rows[..., k, :].reshape(-1, MUSCLE_ROW)
        j = row[:, M_JOINT].astype(int)
        at = np.arange(row.shape[0])
        f_t = muscle_term.tendon_equilibria(row, q.reshape(-1, q.shape[-1])[at, j],
                                            qd.reshape(-1, qd.shape[-1])[at, j])
        if not np.all(np.isfinite(f_t)):
            bad = row[~np.isfinite(f_t)][0]
            raise InputError(f"{name}.tendon_slack_length_m", float(bad[M_LTS]),
                             "a slack length with which a tendon force from "
                             f"{-bad[muscle_term.M_TC3]:g} to 5 Fmax balances the fiber at the "
                             "initial angle",
                             "the fiber is far from its optimal length there: check "
                             "optimal_angle_deg and the initial angle")
        out[f"{name}_tendon_force_norm"] = f_t.reshape(rows.shape[:-2]) if rows.ndim == 3 \
            else f_t[0]
    return out


def joint_angles(sigma: np.ndarray, base: float, theta: np.ndarray) -> np.ndarray:
    """Clinical joint angles q_j = sigma_j (theta_j - theta_{j-1}), theta_{-1} = ``base``, of
    segment angles over the last axis: the one map of every model (with base 0 it maps the
    rates too). The compiled code writes the same expression out per joint."""
    theta = np.asarray(theta, dtype=float)
    q = np.empty(theta.shape)
    np.subtract(theta[..., :1], base, out=q[..., :1])
    np.subtract(theta[..., 1:], theta[..., :-1], out=q[..., 1:])
    if np.any(np.asarray(sigma) != 1.0):
        q *= sigma
    return q


def segment_angles(sigma: np.ndarray, base: float, q: np.ndarray) -> np.ndarray:
    """The inverse of :func:`joint_angles` over the last axis: theta_j = theta_{j-1} +
    sigma_j q_j (sigma_j = +-1), theta_{-1} = ``base``, accumulated joint by joint."""
    q = np.asarray(q, dtype=float)
    theta = np.empty(q.shape)
    prev: Any = base
    for j in range(q.shape[-1]):
        prev = prev + sigma[j] * q[..., j]
        theta[..., j] = prev
    return theta
