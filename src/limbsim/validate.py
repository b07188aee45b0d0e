"""``make validate``: every cross-check of limbsim against OpenSim, MuJoCo, the literature and the
seeds, with its measured figure, its tolerance and pass/fail, written to ``docs/validation.md``.

    python -m limbsim.validate --out docs/validation.md [--duration S]

:func:`main` returns 1 if any check fails (or a peer simulator cannot be imported), so CI fails
when a figure leaves its tolerance; ``tests/test_validation.py`` runs the same checks (a shorter
simulated time for the peers) in ``make test``. The report is generated, never edited by hand.

Peer comparisons (:func:`peer_checks`), each for the knee (course and Winter segments), the arm
and the leg (course and Winter), exported with :func:`limbsim.io.export.osim.chain_to_osim` and
:func:`limbsim.io.export.mjcf.chain_to_mjcf` and loaded from the files:

- the file loads without a warning (OpenSim's log at level ``warn``);
- the COM positions and the joint-space mass matrix at 20 random configurations (OpenSim:
  ``SimbodyMatterSubsystem.calcM`` after realizing Position; MuJoCo: ``mj_fullM``), against
  limbsim's J^-T M(theta) J^-1 with J = dq/dtheta;
- 5 s from rest at the same state, limbsim's RK4 at dt 1e-4 s against OpenSim's ``Manager``
  (Runge-Kutta-Merson at accuracy 1e-10, states read by integrating to each 10 ms grid time) and
  MuJoCo's RK4 at the same dt (compared every 1 ms), for three force sets: none (free swing,
  where the mechanical energy must be conserved), viscous damping only, and damping plus the
  double-exponential passive moments (OpenSim: ``ExpressionBasedCoordinateForce``; MuJoCo: joint
  damping plus the ``mjcb_passive`` callback of :mod:`limbsim.io.export.mjcf`). For each run the
  largest joint-angle difference and the largest difference of the mechanical energy T + V
  (OpenSim ``calcKineticEnergy + calcPotentialEnergy``; MuJoCo ``data.energy``), relative to the
  run's energy scale max(T) + max|V|. A position error dq moves T + V by at most about
  max|dV/dq| dq ~ (energy scale) dq, so the energy tolerance is the angle tolerance in those
  units.

Trajectory differences measure the models only where the motion is well conditioned: each free
swing's note gives how much a 1e-10 rad change of its initial state grows over the run. An
undamped triple pendulum released far enough is chaotic; :func:`conditioning_study` shows it for
the leg released from hip 40, knee 30, ankle 10 deg (a 1e-10 rad change grows 4e3 to 2.4e4-fold
in 5 s, so even MuJoCo's identical RK4 scheme differs by its round-off amplified to ~1e-10 rad and
OpenSim at accuracy 1e-10 by ~1e-6 rad, converging as the accuracy is tightened). That study is
reported, not a criterion; the criteria use the leg released from hip 30, knee 20, ankle 10 deg.
limbsim's own RK4 error is reported for every run (dt 1e-4 against dt 5e-5) and must stay below a
tenth of the OpenSim tolerance.

Literature checks (:func:`literature_checks`; literature.md sections 3 and 5): the small-swing
period of Winter's shank+foot pendulum for 160 cm / 60 kg (1.188 s computed in literature.md) and
against the typical healthy trace's periods (1.10 s); the simulated ``knee-pendulum`` scenario's
damped period, damping ratio and relaxation index against the same trace and the healthy cut-off
(RI > 1.2; normal ~1.6 per Bajd & Vodovnik 1984, unverified).

Seed constants (:func:`seed_constant_checks`): the arm's K11 ... G3 (BW 70 kg, BH 1.72 m,
g 9.81, table ``course``) and the knee's L, m, I, m L^2/4, D and m g L/2 (g 9.8) as printed in the
course documents, to half a unit of the last printed digit, from the constants that
``limbsim model ... --json`` prints (:func:`limbsim.analysis.matrix_form.to_dict`).

References
----------
- Seth A et al. (2018). OpenSim: simulating musculoskeletal dynamics and neuromuscular control
  to study human and animal movement. PLoS Comput Biol 14:e1006223.
- Todorov E, Erez T, Tassa Y (2012). MuJoCo: a physics engine for model-based control. IROS
  2012, 5026-5033.
- Whelan A et al. (2018). J NeuroEng Rehabil 15:68, doi:10.1186/s12984-018-0411-x (relaxation
  index); typical trace: omicsonline.org 2161-0673-S6-001, Fig 1 (literature.md section 3).
- Winter DA. Biomechanics and Motor Control of Human Movement, Table 4.1 (literature.md 4a).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from limbsim.model.chain import Chain, build_chain
from limbsim.model.passive_sets import COURSE_ARM_PASSIVE_NORMAL, DAVY_AUDU_1987, PassiveParams
from limbsim.model.subject import Subject

Array = NDArray[np.float64]

# -- settings and tolerances ----------------------------------------------------------------
#: The subject of every peer comparison, and its gravity (m/s^2).
SUBJECT = Subject(70.0, 1.72)
GRAVITY_M_S2 = 9.81
#: limbsim's and MuJoCo's RK4 step (s), the simulated time (s) and OpenSim's default accuracy.
DT_S = 1e-4
DURATION_S = 5.0
OPENSIM_ACCURACY = 1e-10
#: OpenSim states are compared every this many RK4 steps (10 ms), MuJoCo's every MUJOCO_EVERY
#: steps (1 ms; MuJoCo steps in between without returning to Python).
OPENSIM_EVERY = 100
MUJOCO_EVERY = 10
#: Random configurations of the mass-matrix and COM comparisons.
N_CONFIGURATIONS = 20

MASS_MATRIX_REL_TOL = 1e-12
COM_TOL_M = 1e-12
OPENSIM_ANGLE_TOL_RAD = 1e-8
MUJOCO_ANGLE_TOL_RAD = 1e-10
#: limbsim's own RK4 error (dt against dt/2) must stay below this, rad: a tenth of the OpenSim
#: tolerance, so that the OpenSim rows measure the models and not limbsim's integrator.
LIMBSIM_RK4_ERROR_TOL_RAD = 1e-9
#: Energy drift of an undamped run, relative to its energy scale: RK4 at dt 1e-4 (limbsim,
#: MuJoCo) and OpenSim at its accuracy.
RK4_ENERGY_DRIFT_REL_TOL = 1e-10
OPENSIM_ENERGY_DRIFT_REL_TOL = 1e-8

#: Every (model, table) of the peer comparisons.
PEER_MODELS: tuple[tuple[str, str], ...] = (("knee", "course"), ("knee", "winter"),
                                            ("arm", "course"), ("arm", "winter"),
                                            ("leg", "course"), ("leg", "winter"))

#: Initial joint angles (deg), from rest: the pendulum test's release from full extension; the
#: course's arm posture (arm-passive-normal.toml); a raised, bent leg (inside every passive
#: neutral zone of Davy & Audu 1987).
STARTS_DEG: dict[str, dict[str, float]] = {
    "knee": {"knee": 0.0},
    "arm": {"shoulder": 35.0, "elbow": 20.0, "wrist": 10.0},
    "leg": {"hip": 30.0, "knee": 20.0, "ankle": 10.0},
}
#: The chaotic start of :func:`conditioning_study` (the undamped leg), deg.
CHAOTIC_LEG_START_DEG = {"hip": 40.0, "knee": 30.0, "ankle": 10.0}
#: OpenSim accuracies of :func:`conditioning_study`.
CONDITIONING_ACCURACIES = (1e-10, 1e-13)

#: Passive sets of the "passive" case: Davy & Audu 1987 (per rad) for the knee and the leg, the
#: course arm program's normal set (exponents per degree, converted by both exports) for the arm.
PASSIVE_SETS: dict[str, Mapping[str, PassiveParams]] = {
    "knee": DAVY_AUDU_1987, "leg": DAVY_AUDU_1987, "arm": COURSE_ARM_PASSIVE_NORMAL}

#: The force cases, in the table's order.
CASE_NAMES = ("free", "damped", "passive")
CASE_TITLES = {"free": "free swing (no damping, no passive moment)",
               "damped": "damped swing (viscous c only)",
               "passive": "passive moments (c + double exponential)"}


@dataclass(frozen=True)
class Case:
    """One simulated comparison: a chain, a force set, a start and the peers' settings.

    Attributes
    ----------
    kind, table
        The chain.
    name
        ``free``, ``damped`` or ``passive``.
    start_deg
        Initial joint angles, deg (from rest).
    passive
        ``{joint: params}`` for :func:`limbsim.sim.simulation.simulate`, or None.
    opensim_accuracy
        OpenSim's integrator accuracy for this case.
    """

    kind: str
    table: str
    name: str
    start_deg: Mapping[str, float]
    passive: Mapping[str, Any] | None
    opensim_accuracy: float = OPENSIM_ACCURACY


def _damping_only(params: Mapping[str, PassiveParams], joints: Sequence[str]
                  ) -> dict[str, SimpleNamespace]:
    """The viscous part of ``params`` alone (k1 = k3 = 0)."""
    return {j: SimpleNamespace(c=params[j].c, k1=0.0, k2=0.0, k3=0.0, k4=0.0, phi1_deg=-1.0,
                               phi2_deg=1.0, exponent_unit="rad") for j in joints}


def make_case(kind: str, table: str, name: str) -> Case:
    """The :class:`Case` ``name`` (:data:`CASE_NAMES`) of the ``kind``/``table`` chain."""
    chain = chain_of(kind, table)
    sets = PASSIVE_SETS[kind]
    passive: Mapping[str, Any] | None
    if name == "free":
        passive = None
    elif name == "damped":
        passive = _damping_only(sets, chain.joints)
    elif name == "passive":
        passive = {j: sets[j] for j in chain.joints}
    else:
        raise ValueError(f"unknown case {name!r}; cases: {', '.join(CASE_NAMES)}")
    return Case(kind, table, name, STARTS_DEG[kind], passive)


def all_cases() -> tuple[Case, ...]:
    """Every (model, table, force case) of :data:`PEER_MODELS` x :data:`CASE_NAMES`."""
    return tuple(make_case(k, t, n) for k, t in PEER_MODELS for n in CASE_NAMES)


def chain_of(kind: str, table: str) -> Chain:
    """The chain of the peer comparisons (:data:`SUBJECT`, :data:`GRAVITY_M_S2`)."""
    return build_chain(kind, SUBJECT, table, GRAVITY_M_S2)


def random_configurations(chain: Chain, count: int = N_CONFIGURATIONS, seed: int = 2
                          ) -> list[Array]:
    """``count`` joint-angle vectors uniform in [-pi, pi)^n (rad)."""
    rng = np.random.default_rng(seed)
    return [rng.uniform(-math.pi, math.pi, chain.n) for _ in range(count)]


def joint_mass_matrix(chain: Chain, q: Array) -> Array:
    """limbsim's mass matrix in joint coordinates, J^-T M(theta(q)) J^-1 (J = dq/dtheta)."""
    Jinv = np.linalg.inv(chain.joint_jacobian())
    out: Array = Jinv.T @ chain.mass_matrix(chain.segment_angles(q)) @ Jinv
    return out


# -- limbsim ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Trajectory:
    """Joint angles (rad) and mechanical energy T + V (J) at times ``t`` (s)."""

    t: Array
    q: Array
    energy: Array

    def every(self, k: int) -> Trajectory:
        """Every ``k``-th sample."""
        return Trajectory(self.t[::k], self.q[::k], self.energy[::k])


def limbsim_trajectory(case: Case, *, dt: float = DT_S, duration: float = DURATION_S,
                       start_deg: Mapping[str, float] | None = None) -> Trajectory:
    """limbsim's RK4 run of ``case`` (every step); energy = kinetic + gravitational."""
    from limbsim.sim.simulation import simulate

    chain = chain_of(case.kind, case.table)
    res = simulate(chain, initial_deg=dict(start_deg or case.start_deg), passive=case.passive,
                   solver="rk4", dt=dt, duration=duration)
    if res.status != "completed":
        raise RuntimeError(f"limbsim run of {case} stopped: {res.message}")
    q = np.radians(np.column_stack([res[f"{j}_deg"] for j in chain.joints]))
    return Trajectory(res.t, q, res["kinetic_energy_j"] + res["potential_energy_j"])


def energy_scale(traj: Trajectory, chain: Chain) -> float:
    """max(T) + max|V| over the run, J: the unit of the energy rows."""
    V = np.array([chain.potential_energy(chain.segment_angles(q)) for q in traj.q])
    T = traj.energy - V
    return float(np.max(T) + np.max(np.abs(V)))


# -- OpenSim ------------------------------------------------------------------------------------
def import_opensim() -> Any:
    """``opensim``, with its log file switched off and its console log at level ``warn``."""
    import opensim

    opensim.Logger.removeFileSink()  # no opensim.log in the working directory
    opensim.Logger.setLevelString("warn")
    return opensim


class OpenSimPeer:
    """An exported chain loaded in OpenSim from its ``.osim`` file.

    Parameters
    ----------
    chain, passive
        As for :func:`limbsim.io.export.osim.chain_to_osim`.

    Attributes
    ----------
    model, state
        The ``opensim.Model`` and its initialized ``SimTK::State``.
    warnings
        What OpenSim logged at level ``warn`` or above while loading and initializing.
    """

    def __init__(self, chain: Chain, passive: Mapping[str, Any] | None = None) -> None:
        from limbsim.io.export.osim import chain_to_osim

        osim = import_opensim()
        self.osim = osim
        self.chain = chain
        sink = osim.StringLogSink()
        osim.Logger.addSink(sink)
        try:
            with tempfile.TemporaryDirectory() as folder:
                path = Path(folder) / "model.osim"
                path.write_text(chain_to_osim(chain, passive=passive), encoding="utf-8")
                self.model = osim.Model(str(path))
                self.state = self.model.initSystem()
        finally:
            osim.Logger.removeSink(sink)
        self.warnings = sink.getString()
        coords = self.model.getCoordinateSet()
        self.coordinates = [coords.get(j) for j in chain.joints]
        self.bodies = [self.model.getBodySet().get(s.name) for s in chain.segments]

    def set_state(self, q: ArrayLike, qd: ArrayLike | None = None) -> None:
        """Coordinate values (rad) and speeds (rad/s); no constraints to enforce."""
        qv = np.asarray(q, dtype=np.float64)
        qdv = np.zeros_like(qv) if qd is None else np.asarray(qd, dtype=np.float64)
        for i, c in enumerate(self.coordinates):
            c.setValue(self.state, float(qv[i]), False)
            c.setSpeedValue(self.state, float(qdv[i]))

    def mass_matrix(self, q: ArrayLike) -> Array:
        """``calcM`` at ``q`` after realizing Position, kg m^2."""
        self.set_state(q)
        self.model.realizePosition(self.state)
        M = self.osim.Matrix()
        self.model.getMatterSubsystem().calcM(self.state, M)
        n = self.chain.n
        return np.array([[M.get(i, j) for j in range(n)] for i in range(n)])

    def com_positions(self, q: ArrayLike) -> Array:
        """Ground positions (x, y, z) of the bodies' mass centers at ``q``, m."""
        self.set_state(q)
        self.model.realizePosition(self.state)
        out = np.empty((self.chain.n, 3))
        for i, body in enumerate(self.bodies):
            p = body.findStationLocationInGround(self.state, body.getMassCenter())
            out[i] = [p.get(0), p.get(1), p.get(2)]
        return out

    def _energy(self, state: Any) -> float:
        """``calcKineticEnergy + calcPotentialEnergy`` of ``state``, J."""
        self.model.realizeVelocity(state)
        return float(self.model.calcKineticEnergy(state) + self.model.calcPotentialEnergy(state))

    def trajectory(self, q0: ArrayLike, times: ArrayLike, *,
                   accuracy: float = OPENSIM_ACCURACY) -> Trajectory:
        """From rest at ``q0``: ``Manager`` (default integrator) at ``accuracy``, integrating to
        each of ``times`` (the first is the start, 0) and reading the state there."""
        times = np.asarray(times, dtype=np.float64)
        self.set_state(q0)
        self.state.setTime(float(times[0]))
        manager = self.osim.Manager(self.model)
        manager.setIntegratorAccuracy(accuracy)
        manager.initialize(self.state)
        q = np.empty((len(times), self.chain.n))
        e = np.empty(len(times))
        state = self.state
        for k, t in enumerate(times):
            if k > 0:
                state = manager.integrate(float(t))  # the manager's own state: not kept
            q[k] = [c.getValue(state) for c in self.coordinates]
            e[k] = self._energy(state)
        return Trajectory(times, q, e)


# -- MuJoCo -------------------------------------------------------------------------------------
class MuJoCoPeer:
    """An exported chain loaded in MuJoCo from its MJCF (RK4 at ``dt``, energy enabled).

    Parameters
    ----------
    chain, passive
        As for :func:`limbsim.io.export.mjcf.chain_to_mjcf`; the elastic part of ``passive`` is
        applied through :func:`limbsim.io.export.mjcf.mujoco_passive_callback` while stepping.
    dt
        ``<option timestep>``, s.
    """

    def __init__(self, chain: Chain, passive: Mapping[str, Any] | None = None,
                 dt: float = DT_S) -> None:
        import mujoco

        from limbsim.io.export.mjcf import chain_to_mjcf, mujoco_passive_callback

        self.mujoco = mujoco
        self.chain = chain
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "model.xml"
            path.write_text(chain_to_mjcf(chain, passive=passive, timestep=dt), encoding="utf-8")
            self.model = mujoco.MjModel.from_xml_path(str(path))
        self.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        self.data = mujoco.MjData(self.model)
        self.callback = mujoco_passive_callback(chain, passive)
        self.body_ids = [self.model.body(s.name).id for s in chain.segments]

    def mass_matrix(self, q: ArrayLike) -> Array:
        """``mj_fullM`` at ``q``, kg m^2."""
        self.data.qpos[:] = q
        self.mujoco.mj_forward(self.model, self.data)
        out = np.zeros((self.model.nv, self.model.nv))
        try:
            self.mujoco.mj_fullM(self.model, self.data, out)  # MuJoCo >= 3.3
        except TypeError:
            self.mujoco.mj_fullM(self.model, out, self.data.qM)
        return out

    def com_positions(self, q: ArrayLike) -> Array:
        """World positions of the bodies' COMs at ``q`` in limbsim's plane: (x, z, y), m."""
        self.data.qpos[:] = q
        self.mujoco.mj_kinematics(self.model, self.data)
        return np.array([self.data.xipos[b][[0, 2, 1]] for b in self.body_ids])

    def trajectory(self, q0: ArrayLike, nsteps: int, every: int = 1) -> Trajectory:
        """``nsteps`` RK4 steps from rest at ``q0``; qpos and T + V after every ``every``-th
        step (``nsteps`` a multiple of ``every``)."""
        from limbsim.io.export.mjcf import installed_passive_callback

        if nsteps % every:
            raise ValueError(f"nsteps = {nsteps} is not a multiple of every = {every}")
        mj, model, data = self.mujoco, self.model, self.data
        mj.mj_resetData(model, data)
        data.qpos[:] = q0
        count = nsteps // every + 1
        q = np.empty((count, self.chain.n))
        e = np.empty(count)
        with installed_passive_callback(self.callback if self.callback.joints else None):
            for k in range(count):
                if k > 0:
                    mj.mj_step(model, data, every)
                q[k] = data.qpos
                # the energy of this state: mj_step's is that of its last RK4 stage
                mj.mj_forward(model, data)
                e[k] = data.energy[0] + data.energy[1]
        return Trajectory(np.arange(count) * every * model.opt.timestep, q, e)


# -- checks -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Check:
    """One row of the report.

    ``value`` passes if ``value <= tolerance`` (``mode = "max"``), ``value > tolerance``
    (``"min"``) or ``|value - reference| <= tolerance`` (``"near"``). ``reference_text`` is the
    reference as printed in its source, if it has one.
    """

    section: str
    model: str
    table: str
    case: str
    peer: str
    quantity: str
    value: float
    tolerance: float
    mode: str = "max"
    reference: float | None = None
    note: str = ""
    reference_text: str = ""

    @property
    def passed(self) -> bool:
        """Whether the figure is within its tolerance (NaN never is)."""
        if not math.isfinite(self.value):
            return False
        if self.mode == "max":
            return self.value <= self.tolerance
        if self.mode == "min":
            return self.value > self.tolerance
        if self.mode == "near":
            return self.reference is not None and abs(self.value - self.reference) <= self.tolerance
        raise ValueError(f"unknown mode {self.mode!r}")

    @property
    def criterion(self) -> str:
        """The tolerance as text."""
        if self.mode == "max":
            return f"<= {_g(self.tolerance)}"
        if self.mode == "min":
            return f"> {_g(self.tolerance)}"
        return f"{self.reference_text or _g(self.reference)} +- {_g(self.tolerance)}"


def _g(x: float | None, digits: int = 3) -> str:
    if x is None:
        return ""
    if x == 0.0:
        return "0"
    ax = abs(x)
    return f"{x:.{digits - 1}e}" if ax < 1e-3 or ax >= 1e5 else f"{x:.{digits + 1}g}"


def _rel_matrix_difference(got: Array, expected: Array) -> float:
    return float(np.abs(got - expected).max() / np.abs(expected).max())


def _structure_checks(peer_name: str, kind: str, table: str, mass_matrix: Callable[[Array], Array],
                      com: Callable[[Array], Array]) -> list[Check]:
    chain = chain_of(kind, table)
    qs = random_configurations(chain)
    dM = max(_rel_matrix_difference(mass_matrix(q), joint_mass_matrix(chain, q)) for q in qs)
    dx = 0.0
    for q in qs:
        got = com(q)
        expected = chain.com_positions(chain.segment_angles(q))
        dx = max(dx, float(np.abs(got[:, :2] - expected).max()), float(np.abs(got[:, 2]).max()))
    return [
        Check("peer", kind, table, f"COM positions, {len(qs)} random q", peer_name, "max |dx| (m)",
              dx, COM_TOL_M),
        Check("peer", kind, table, f"mass matrix, {len(qs)} random q", peer_name,
              "max |dM| / max |M|", dM, MASS_MATRIX_REL_TOL),
    ]


def _trajectory_rows(case: Case, peer: str, ours: Trajectory, theirs: Trajectory, scale: float,
                     angle_tol: float, drift_tol: float, note: str = "") -> list[Check]:
    dq = float(np.abs(ours.q - theirs.q).max())
    dE = float(np.abs(ours.energy - theirs.energy).max()) / scale
    title = CASE_TITLES[case.name]
    rows = [Check("peer", case.kind, case.table, title, peer, "max |dq| (rad)", dq, angle_tol,
                  note=note),
            Check("peer", case.kind, case.table, title, peer, "max |d(T+V)| / E", dE, angle_tol)]
    if case.name == "free":
        drift = float(np.abs(theirs.energy - theirs.energy[0]).max()) / scale
        rows.append(Check("peer", case.kind, case.table, title, peer,
                          "energy drift max |T+V - E0| / E", drift, drift_tol))
    return rows


#: Size of the initial-state change of :func:`perturbation_growth`, rad.
PERTURBATION_RAD = 1e-10


def perturbation_growth(case: Case, duration: float = DURATION_S) -> float:
    """Conditioning of a run: max |dq(t)| / |dq(0)| for a :data:`PERTURBATION_RAD` change of
    the first joint's initial angle (limbsim RK4, dt 1e-4)."""
    start = dict(case.start_deg)
    first = chain_of(case.kind, case.table).joints[0]
    start[first] = start.get(first, 0.0) + math.degrees(PERTURBATION_RAD)
    a = limbsim_trajectory(case, duration=duration)
    b = limbsim_trajectory(case, duration=duration, start_deg=start)
    return float(np.abs(a.q - b.q).max()) / PERTURBATION_RAD


def _growth_note(case: Case, duration: float) -> str:
    joint = chain_of(case.kind, case.table).joints[0]
    return (f"conditioning: a {PERTURBATION_RAD:g} rad change of the initial {joint} angle "
            f"grows {perturbation_growth(case, duration):.2g}-fold over {duration:g} s")


def limbsim_checks(cases: Iterable[Case], duration: float = DURATION_S) -> list[Check]:
    """limbsim's own integration: RK4 error (dt against dt/2) and energy drift when undamped."""
    rows = []
    for case in cases:
        chain = chain_of(case.kind, case.table)
        ours = limbsim_trajectory(case, duration=duration)
        half = limbsim_trajectory(case, dt=DT_S / 2, duration=duration).every(2)
        title = CASE_TITLES[case.name]
        rows.append(Check("self", case.kind, case.table, title, "limbsim RK4 dt/2",
                          "max |dq| (rad)", float(np.abs(ours.q - half.q).max()),
                          LIMBSIM_RK4_ERROR_TOL_RAD,
                          note=_growth_note(case, duration) if case.name == "free" else ""))
        if case.name == "free":
            scale = energy_scale(ours, chain)
            drift = float(np.abs(ours.energy - ours.energy[0]).max()) / scale
            rows.append(Check("self", case.kind, case.table, title, "limbsim",
                              "energy drift max |T+V - E0| / E", drift, RK4_ENERGY_DRIFT_REL_TOL))
    return rows


def opensim_checks(cases: Iterable[Case], duration: float = DURATION_S) -> list[Check]:
    """Every OpenSim row: loading, COM, mass matrix and the trajectories of ``cases``."""
    osim = import_opensim()
    peer_name = f"OpenSim {osim.GetVersion().split('-')[0]}"
    rows: list[Check] = []
    done: set[tuple[str, str]] = set()
    nsteps = int(round(duration / DT_S))
    grid = np.arange(0, nsteps + 1, OPENSIM_EVERY) * DT_S
    for case in cases:
        chain = chain_of(case.kind, case.table)
        peer = OpenSimPeer(chain, case.passive)
        if (case.kind, case.table) not in done:
            done.add((case.kind, case.table))
            rows.append(Check("peer", case.kind, case.table, "file loads (with passive forces)",
                              peer_name, "warnings logged", float(len(peer.warnings.splitlines())),
                              0.0, note=peer.warnings.strip().replace("\n", " / ")))
            rows += _structure_checks(peer_name, case.kind, case.table, peer.mass_matrix,
                                      peer.com_positions)
        ours = limbsim_trajectory(case, duration=duration)
        q0 = np.radians([case.start_deg.get(j, 0.0) for j in chain.joints])
        theirs = peer.trajectory(q0, grid, accuracy=case.opensim_accuracy)
        note = "" if case.opensim_accuracy == OPENSIM_ACCURACY else (
            f"OpenSim accuracy {case.opensim_accuracy:g}")
        rows += _trajectory_rows(case, peer_name, ours.every(OPENSIM_EVERY), theirs,
                                 energy_scale(ours, chain), OPENSIM_ANGLE_TOL_RAD,
                                 OPENSIM_ENERGY_DRIFT_REL_TOL, note)
    return rows


def mujoco_checks(cases: Iterable[Case], duration: float = DURATION_S) -> list[Check]:
    """Every MuJoCo row: COM, mass matrix and the trajectories of ``cases`` (every step)."""
    import mujoco

    peer_name = f"MuJoCo {mujoco.__version__}"
    rows: list[Check] = []
    done: set[tuple[str, str]] = set()
    nsteps = int(round(duration / DT_S))
    for case in cases:
        chain = chain_of(case.kind, case.table)
        peer = MuJoCoPeer(chain, case.passive)
        if (case.kind, case.table) not in done:
            done.add((case.kind, case.table))
            rows += _structure_checks(peer_name, case.kind, case.table, peer.mass_matrix,
                                      peer.com_positions)
        ours = limbsim_trajectory(case, duration=duration)
        q0 = np.radians([case.start_deg.get(j, 0.0) for j in chain.joints])
        theirs = peer.trajectory(q0, nsteps, MUJOCO_EVERY)
        rows += _trajectory_rows(case, peer_name, ours.every(MUJOCO_EVERY), theirs,
                                 energy_scale(ours, chain), MUJOCO_ANGLE_TOL_RAD,
                                 RK4_ENERGY_DRIFT_REL_TOL)
    return rows


@dataclass(frozen=True)
class ConditioningRow:
    """One run of :func:`conditioning_study`: the free leg from a chaotic start.

    Attributes
    ----------
    table
        The leg's segment table.
    growth
        :func:`perturbation_growth` of the run.
    limbsim_rk4_error_rad
        limbsim's RK4 at dt 1e-4 against dt 5e-5, max |dq|.
    mujoco_rad
        max |dq| against MuJoCo's RK4 (None if MuJoCo is not installed).
    opensim_rad
        max |dq| against OpenSim at each of :data:`CONDITIONING_ACCURACIES` (empty without
        OpenSim).
    """

    table: str
    growth: float
    limbsim_rk4_error_rad: float
    mujoco_rad: float | None
    opensim_rad: tuple[tuple[float, float], ...]


def conditioning_study(duration: float = DURATION_S, peers: Sequence[str] = ("opensim", "mujoco")
                       ) -> list[ConditioningRow]:
    """The undamped leg released from :data:`CHAOTIC_LEG_START_DEG`: how chaos, not the model,
    limits a trajectory comparison. Reported in the validation document, not a criterion."""
    rows = []
    nsteps = int(round(duration / DT_S))
    grid = np.arange(0, nsteps + 1, OPENSIM_EVERY) * DT_S
    for table in ("course", "winter"):
        case = replace(make_case("leg", table, "free"), start_deg=CHAOTIC_LEG_START_DEG)
        chain = chain_of("leg", table)
        ours = limbsim_trajectory(case, duration=duration)
        half = limbsim_trajectory(case, dt=DT_S / 2, duration=duration).every(2)
        q0 = np.radians([case.start_deg[j] for j in chain.joints])
        mujoco_rad = None
        if "mujoco" in peers:
            theirs = MuJoCoPeer(chain).trajectory(q0, nsteps, MUJOCO_EVERY)
            mujoco_rad = float(np.abs(ours.every(MUJOCO_EVERY).q - theirs.q).max())
        opensim_rad: list[tuple[float, float]] = []
        if "opensim" in peers:
            peer = OpenSimPeer(chain)
            for accuracy in CONDITIONING_ACCURACIES:
                theirs = peer.trajectory(q0, grid, accuracy=accuracy)
                diff = float(np.abs(ours.every(OPENSIM_EVERY).q - theirs.q).max())
                opensim_rad.append((accuracy, diff))
        rows.append(ConditioningRow(table, perturbation_growth(case, duration),
                                    float(np.abs(ours.q - half.q).max()), mujoco_rad,
                                    tuple(opensim_rad)))
    return rows


# -- literature and seeds -----------------------------------------------------------------------
#: Winter shank+foot small-swing period for 160 cm / 60 kg, s (literature.md 3, computed there
#: from D = 0.306 kg m^2 and m g d = 8.56 N m, so good to about +-0.002 s).
WINTER_PERIOD_160_60_S = 1.188
WINTER_PERIOD_TOL_S = 0.002
#: Periods T1-T3 of the typical healthy pendulum trace, s (literature.md 3: 1.10, 1.10, 1.09 s);
#: the subject is unknown, so a +-10 % band.
TRACE_PERIOD_S = 1.10
TRACE_PERIOD_TOL_S = 0.11
#: Log-decrement damping ratio of the typical trace (literature.md 3: 0.06-0.07).
TRACE_DAMPING_RATIO = 0.065
TRACE_DAMPING_RATIO_TOL = 0.015
#: Relaxation index cut-off: RI over 1.20 is MAS grade 1 in hemiplegia (literature.md 3).
RI_CUTOFF = 1.2
#: Normal RI of Bajd & Vodovnik (1984), unverified (literature.md 3 [U]).
RI_NORMAL = 1.6


def literature_checks() -> list[Check]:
    """The Winter pendulum period and the ``knee-pendulum`` scenario's pendulum metrics."""
    from limbsim.analysis.pendulum import pendulum_metrics, small_angle_period_s
    from limbsim.sim.simulation import run

    winter = build_chain("knee", Subject(60.0, 1.60), "winter", 9.81)
    period = small_angle_period_s(winter)
    res = run("knee-pendulum")
    m = pendulum_metrics(res.t, res["knee_deg"])
    ri = m.relaxation_index if m.relaxation_index is not None else math.nan
    td = m.damped_period_s if m.damped_period_s is not None else math.nan
    zeta = m.damping_ratio if m.damping_ratio is not None else math.nan
    lit = "literature"
    return [
        Check(lit, "knee", "winter", "small-swing period, 160 cm / 60 kg, g 9.81",
              "literature.md 3 (computed)", "T = 2 pi sqrt(D / m g d) (s)", period,
              WINTER_PERIOD_TOL_S, "near", WINTER_PERIOD_160_60_S),
        Check(lit, "knee", "winter", "small-swing period, 160 cm / 60 kg, g 9.81",
              "typical trace T1-T3", "T (s)", period, TRACE_PERIOD_TOL_S, "near", TRACE_PERIOD_S,
              note="trace periods 1.10, 1.10, 1.09 s; this T has gravity only, the trace's knee "
                   "also passive stiffness"),
        Check(lit, "knee", "winter", "knee-pendulum scenario, damped period",
              "typical trace T1-T3", "median period Td (s)", td, TRACE_PERIOD_TOL_S, "near",
              TRACE_PERIOD_S, note="periods " + ", ".join(f"{p:.3f}" for p in m.periods_s)),
        Check(lit, "knee", "winter", "knee-pendulum scenario, damping ratio",
              "typical trace (0.06-0.07)", "log-decrement zeta", zeta, TRACE_DAMPING_RATIO_TOL,
              "near", TRACE_DAMPING_RATIO, note=f"{m.number_of_oscillations} oscillations"),
        Check(lit, "knee", "winter", "knee-pendulum scenario, relaxation index",
              "healthy cut-off (MAS 1 above)", "RI = F1amp / Plat", ri, RI_CUTOFF, "min",
              note=(f"R2n = RI / {RI_NORMAL:g} = {ri / RI_NORMAL:.3f} (normal RI ~{RI_NORMAL:g}, "
                    f"Bajd & Vodovnik 1984, unverified); typical trace RI 1.87")),
    ]


#: The arm constants as printed in the course's "Summary of Constants" (BW 70, BH 1.72, g 9.81).
SEED_ARM_CONSTANTS = {"K11": "0.185", "K22": "0.053", "K33": "0.00136", "K12": "0.072",
                      "K13": "0.006", "K23": "0.0055", "G1": "6.95", "G2": "2.39", "G3": "0.20"}
#: The knee constants as printed in the course's knee matrix form (BW 70, BH 1.72, g 9.8).
SEED_KNEE_CONSTANTS = {"L": "0.437525", "m": "3.22", "I": "0.2054661882",
                       "mL^2/4": "0.1540996411", "D": "0.3595658293", "mgL/2": "6.90326945"}


def _half_unit(printed: str) -> float:
    """Half a unit of the last printed digit."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0 ** -decimals


def seed_constant_checks() -> list[Check]:
    """The seeds' printed constants against ``limbsim model ... --json``'s ``constants``."""
    from limbsim.analysis.matrix_form import to_dict
    from limbsim.model.chain import build_model

    subject = Subject(70.0, 1.72)
    arm = to_dict(build_model("arm", subject, "course", 9.81))["constants"]
    knee = to_dict(build_model("knee", subject, "course", 9.8))["constants"]
    knee_values = {"L": knee["L"], "m": knee["m"], "I": knee["I"],
                   "mL^2/4": knee["m"] * knee["d"] ** 2, "D": knee["D"], "mgL/2": knee["mgL_2"]}
    rows = []
    for model, printed, values, g in (("arm", SEED_ARM_CONSTANTS, arm, 9.81),
                                      ("knee", SEED_KNEE_CONSTANTS, knee_values, 9.8)):
        for name, text in printed.items():
            rows.append(Check("seed", model, "course", f"constant {name} (BW 70, BH 1.72, g {g:g})",
                              "course documents", name, float(values[name]), _half_unit(text),
                              "near", float(text), reference_text=text))
    return rows


# -- the report ---------------------------------------------------------------------------------
@dataclass
class Report:
    """Every check, plus what could not be run."""

    checks: list[Check] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    conditioning: list[ConditioningRow] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True if every check passed and every peer ran."""
        return not self.missing and all(c.passed for c in self.checks)


def collect(*, duration: float = DURATION_S, peers: Sequence[str] = ("opensim", "mujoco"),
            cases: Sequence[Case] | None = None, conditioning: bool = True) -> Report:
    """Run the checks: limbsim's own, the peers' (``duration`` s of simulation), the
    literature's and the seeds', and (if ``conditioning``) the :func:`conditioning_study`.
    A peer that cannot be imported is listed in ``missing``."""
    cases = tuple(all_cases() if cases is None else cases)
    report = Report()
    report.checks += limbsim_checks(cases, duration)
    runners: dict[str, Callable[[Iterable[Case], float], list[Check]]] = {
        "opensim": opensim_checks, "mujoco": mujoco_checks}
    available = []
    for name in peers:
        try:
            report.checks += runners[name](cases, duration)
            available.append(name)
        except ImportError as exc:
            report.missing.append(f"{name}: {exc}")
    report.checks += literature_checks()
    report.checks += seed_constant_checks()
    report.versions = peer_versions(available)
    if conditioning:
        report.conditioning = conditioning_study(duration, available)
    return report


def peer_versions(peers: Iterable[str]) -> dict[str, str]:
    """Full version strings of the importable ``peers`` (and of limbsim)."""
    from limbsim import __version__

    out = {"limbsim": __version__}
    for name in peers:
        if name == "opensim":
            out["OpenSim"] = str(import_opensim().GetVersion())
        elif name == "mujoco":
            import mujoco

            out["MuJoCo"] = str(mujoco.__version__)
    return out


_HEADER = """<!-- Generated by `make validate` ({command}). Do not edit by hand: edit
src/limbsim/validate.py and regenerate. -->

# Validation

Generated by `make validate`, i.e. `{command}`, from `src/limbsim/validate.py`; do not edit by
hand. `make test` runs the same checks (tests/test_validation.py, with {short:g} s of simulated
time for the peers) and fails when a figure leaves its tolerance; tests/test_opensim.py and
tests/test_mujoco.py hold the detailed cross-checks.

Subject of the peer comparisons: {mass:g} kg, {height:g} m, g = {g:g} m/s^2. limbsim: RK4 at
dt = {dt:g} s for {duration:g} s from rest. OpenSim: the exported `.osim` loaded from file,
`Manager` (Runge-Kutta-Merson) at accuracy {acc:g} unless a note says otherwise, compared every
{every:g} s. MuJoCo: the exported MJCF loaded from file, RK4 at the same dt, compared every
{mj_every:g} s, the exponential passive moments through `mjcb_passive`. Joint angles are compared in
clinical coordinates (rad); energies as T + V relative to the run's energy scale
E = max(T) + max|V|. Initial joint angles (deg), at rest: {knee} (seated knee); {arm};
{leg}. Passive moments: Davy & Audu 1987 (knee, leg), the course arm program's normal set (arm,
exponents per degree).
"""


def _row(c: Check) -> str:
    value = {"near": f"{c.value:.10g}", "min": f"{c.value:.6g}"}.get(c.mode) or _g(c.value)
    cells = [c.model, c.table, c.case, c.peer, c.quantity, value, c.criterion,
             "pass" if c.passed else "**FAIL**", c.note]
    return "| " + " | ".join(str(x).replace("|", "\\|") for x in cells) + " |"


def render(report: Report, *, command: str, duration: float = DURATION_S) -> str:
    """The Markdown report."""
    def start(kind: str) -> str:
        return ", ".join(f"{j} {v:g}" for j, v in STARTS_DEG[kind].items())

    lines = [_HEADER.format(command=command, short=TEST_DURATION_S, mass=SUBJECT.mass_kg,
                            height=SUBJECT.height_m, g=GRAVITY_M_S2, dt=DT_S, duration=duration,
                            acc=OPENSIM_ACCURACY, every=OPENSIM_EVERY * DT_S,
                            mj_every=MUJOCO_EVERY * DT_S, knee=start("knee"),
                            arm=start("arm"), leg=start("leg"))]
    failed = [c for c in report.checks if not c.passed]
    lines.append("Versions: " + ", ".join(f"{k} {v}" for k, v in report.versions.items()) + ".\n")
    lines.append(f"**{len(report.checks) - len(failed)} of {len(report.checks)} checks pass**"
                 + (f"; {len(failed)} fail." if failed else "."))
    for m in report.missing:
        lines.append(f"\n**Not run: {m}**")
    head = ("| model | table | case | peer | quantity | measured | tolerance | result | note |\n"
            "|---|---|---|---|---|---|---|---|---|")
    sections = (("peer", "Peers: OpenSim and MuJoCo against limbsim"),
                ("self", "limbsim's own integration error"),
                ("literature", "Literature"),
                ("seed", "The seeds' printed constants (table `course`)"))
    for key, title in sections:
        rows = [c for c in report.checks if c.section == key]
        if not rows:
            continue
        lines += ["", f"## {title}", "", head] + [_row(c) for c in rows]
    if report.conditioning:
        chaotic = ", ".join(f"{j} {v:g}" for j, v in CHAOTIC_LEG_START_DEG.items())
        accs = CONDITIONING_ACCURACIES
        lines += ["", "## Conditioning: the undamped leg from a chaotic start (reported, not a "
                  "criterion)", "",
                  f"The free leg released from {chaotic} deg, {duration:g} s: the growth of a "
                  f"{PERTURBATION_RAD:g} rad change of the initial hip angle, and the largest "
                  "joint-angle differences (rad). Round-off and integration errors are amplified "
                  "as much as that change, so this run cannot resolve the model better than "
                  "about growth x error; OpenSim converges towards limbsim as its accuracy is "
                  "tightened. The criteria above use the well-conditioned start "
                  f"({start('leg')} deg).", "",
                  "| table | growth | limbsim RK4 dt vs dt/2 | MuJoCo RK4 | "
                  + " | ".join(f"OpenSim accuracy {a:g}" for a in accs) + " |",
                  "|---|---|---|---|" + "---|" * len(accs)]
        for r in report.conditioning:
            osim = dict(r.opensim_rad)
            lines.append(f"| {r.table} | {r.growth:.2g} | {_g(r.limbsim_rk4_error_rad)} | "
                         f"{_g(r.mujoco_rad) or 'not run'} | "
                         + " | ".join(_g(osim.get(a)) or "not run" for a in accs) + " |")
    lines += ["", "## Notes", "",
              "- The MuJoCo trajectories agree to round-off because MuJoCo's RK4 with explicit "
              "joint damping and the passive callback at every stage is the same scheme as "
              "limbsim's; OpenSim integrates with its own error-controlled Runge-Kutta-Merson, so "
              "its rows also bound both integrators' errors.",
              "- OpenSim's `ExpressionBasedCoordinateForce` has no potential energy, so T + V is "
              "the mechanical energy in every case; it is conserved only in the free swing.",
              "- The course's two-angle `knee-spherical` model is not exported (not a rigid body "
              "on a joint; see `limbsim.io.export.cli_export`).",
              "- Literature figures tagged unverified in literature.md (RI ~1.6) are notes, not "
              "criteria."]
    return "\n".join(lines) + "\n"


#: Simulated time of the peers in tests/test_validation.py, s.
TEST_DURATION_S = 1.0

_COMMAND = "python -m limbsim.validate --out docs/validation.md"


def main(argv: Sequence[str] | None = None) -> int:
    """Run every check, write the report, print the failures; 0 if all pass, else 1."""
    parser = argparse.ArgumentParser(prog="python -m limbsim.validate", description=__doc__.split(
        "\n\n")[0] if __doc__ else None)
    parser.add_argument("--out", default="docs/validation.md", metavar="FILE",
                        help="the Markdown report to write (default docs/validation.md)")
    parser.add_argument("--duration", type=float, default=DURATION_S, metavar="S",
                        help=f"simulated time of the peer comparisons (default {DURATION_S:g} s)")
    args = parser.parse_args(None if argv is None else list(argv))
    if not (math.isfinite(args.duration) and DT_S * OPENSIM_EVERY <= args.duration <= 60.0):
        parser.error(f"--duration must be between {DT_S * OPENSIM_EVERY:g} and 60 s")
    report = collect(duration=args.duration)
    command = _COMMAND if args.duration == DURATION_S else (
        f"{_COMMAND} --duration {args.duration:g}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render(report, command=command, duration=args.duration), encoding="utf-8")
    failed = [c for c in report.checks if not c.passed]
    for c in failed:
        print(f"FAIL {c.model} {c.table} {c.case} vs {c.peer}: {c.quantity} = {_g(c.value)} "
              f"(tolerance {c.criterion})", file=sys.stderr)
    for m in report.missing:
        print(f"NOT RUN {m}", file=sys.stderr)
    print(f"wrote {out}: {len(report.checks) - len(failed)} of {len(report.checks)} checks pass"
          + ("" if report.ok else "; validation FAILED"))
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
