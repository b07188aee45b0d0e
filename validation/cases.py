"""What the peer comparisons compare, and limbsim's side of them.

Every comparison uses the chains of :data:`PEER_MODELS` built by :func:`chain_of` for
:data:`SUBJECT` (70 kg, 1.72 m) at g = 9.81 m/s^2, each released from rest at
:data:`STARTS_DEG` under three force sets (:data:`CASE_NAMES`): none (free swing, where the
mechanical energy must be conserved), viscous damping only, and damping plus the
double-exponential passive moments of :data:`PASSIVE_SETS`. A :class:`Case` is one such run.

limbsim's side: :func:`limbsim_trajectory` (RK4 at :data:`DT_S` for :data:`DURATION_S`, joint
angles and mechanical energy T + V at every step), :func:`joint_mass_matrix`
(J^-T M(theta) J^-1 with J = dq/dtheta, the mass matrix in the peers' clinical joint
coordinates) and :func:`energy_scale` (max(T) + max|V|, the unit of the energy rows). The peers
of :mod:`validation.peers` return the same :class:`Trajectory`.

The rigid two-angle knee's runs (:data:`SPHERICAL_CASES`) go through the ``knee-spherical-swing``
scenario and ``limbsim export``. The knee with one De Groote muscle (issue #17,
:data:`MUSCLE_CASES`): the seated Winter knee from rest at 90 deg with the Davy & Audu 1987
passive moments and one ``degroote-fregly-2016`` extensor (:func:`degroote_quadriceps`) under
four stimuli, run by :func:`limbsim_muscle` (RK4 at :data:`MUSCLE_DT_S` for
:data:`MUSCLE_DURATION_S`: knee angle, muscle force, fiber length, activation) and its path by
:func:`muscle_path`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from limbsim.model.chain import Chain, build_chain
from limbsim.model.passive_sets import COURSE_ARM_PASSIVE_NORMAL, DAVY_AUDU_1987, PassiveParams
from limbsim.model.subject import Subject

Array = NDArray[np.float64]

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
#: The chaotic start of :func:`validation.checks.conditioning_study` (the undamped leg), deg.
CHAOTIC_LEG_START_DEG = {"hip": 40.0, "knee": 30.0, "ankle": 10.0}

#: Passive sets of the "passive" case: Davy & Audu 1987 (per rad) for the knee and the leg, the
#: course arm program's normal set (exponents per degree, converted by both exports) for the arm.
PASSIVE_SETS: dict[str, Mapping[str, PassiveParams]] = {
    "knee": DAVY_AUDU_1987, "leg": DAVY_AUDU_1987, "arm": COURSE_ARM_PASSIVE_NORMAL}

#: The force cases, in the table's order.
CASE_NAMES = ("free", "damped", "passive")
CASE_TITLES = {"free": "free swing (no damping, no passive moment)",
               "damped": "damped swing (viscous c only)",
               "passive": "passive moments (c + double exponential)"}


def stand_in_knee(*, rigid: bool = True, table: str = "winter") -> SimpleNamespace:
    """A stand-in for :class:`limbsim.model.chain.SphericalKnee` with round numbers (m 3.3 kg,
    d 0.25 m, I_t 0.06 and I_a 0.01 kg m^2, g 9.81): the fields the exporters read."""
    segment = SimpleNamespace(name="shank_foot", mass_kg=3.3, length_m=0.42, com_m=0.25,
                              com_offset_m=0.0, inertia_kg_m2=0.06)
    return SimpleNamespace(table=table, subject=SUBJECT, segment=segment,
                           gravity_m_s2=GRAVITY_M_S2, rigid=rigid,
                           axial_inertia_kg_m2=0.01 if rigid else 0.0, mass_kg=3.3,
                           com_distance_m=0.25, D=0.06 + 3.3 * 0.25**2)


def chain_of(kind: str, table: str) -> Chain:
    """The chain of the peer comparisons (:data:`SUBJECT`, :data:`GRAVITY_M_S2`)."""
    return build_chain(kind, SUBJECT, table, GRAVITY_M_S2)


@dataclass(frozen=True)
class Case:
    """One simulated comparison: a chain, a force set, a start and the peers' settings.

    Attributes
    ----------
    kind, table
        The chain (:func:`chain_of`).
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

    @property
    def chain(self) -> Chain:
        """The chain of ``kind`` and ``table``."""
        return chain_of(self.kind, self.table)

    @property
    def q0_rad(self) -> Array:
        """The initial joint angles in the chain's joint order, rad (0 for a joint not in
        ``start_deg``)."""
        return np.radians([self.start_deg.get(j, 0.0) for j in self.chain.joints])


def viscous_only(c: Mapping[str, float]) -> dict[str, SimpleNamespace]:
    """Passive parameters with the viscous coefficient ``c[joint]`` (N m s/rad) alone: the
    moment -c qdot, k1 = k3 = 0."""
    return {j: SimpleNamespace(c=v, k1=0.0, k2=0.0, k3=0.0, k4=0.0, phi1_deg=-1.0, phi2_deg=1.0,
                               exponent_unit="rad") for j, v in c.items()}


def make_case(kind: str, table: str, name: str) -> Case:
    """The :class:`Case` ``name`` (:data:`CASE_NAMES`) of the ``kind``/``table`` chain."""
    joints = chain_of(kind, table).joints
    sets = PASSIVE_SETS[kind]
    passive: Mapping[str, Any] | None
    if name == "free":
        passive = None
    elif name == "damped":
        passive = viscous_only({j: sets[j].c for j in joints})
    elif name == "passive":
        passive = {j: sets[j] for j in joints}
    else:
        raise ValueError(f"unknown case {name!r}; cases: {', '.join(CASE_NAMES)}")
    return Case(kind, table, name, STARTS_DEG[kind], passive)


def all_cases() -> tuple[Case, ...]:
    """Every (model, table, force case) of :data:`PEER_MODELS` x :data:`CASE_NAMES`."""
    return tuple(make_case(k, t, n) for k, t in PEER_MODELS for n in CASE_NAMES)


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

    chain = case.chain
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


# -- the rigid two-angle knee (knee-spherical with a rigid table; issue #21) ------------------------
#: The scenario the two-angle knee's comparisons run and export (with :data:`SPHERICAL_TABLE`,
#: :data:`SUBJECT` and :data:`GRAVITY_M_S2`), its RK4 step (the scenario's own, s) and OpenSim's
#: accuracy for it (a tighter one than the chains': the pole runs need it; at 1e-10 the planar
#: swing through the pole is off by 2e-8 rad, at 1e-8 by 1.2e-7).
SPHERICAL_SCENARIO = "knee-spherical-swing"
SPHERICAL_TABLE = "winter"
SPHERICAL_DT_S = 5e-4
SPHERICAL_OPENSIM_ACCURACY = 1e-12
#: MuJoCo's states are compared every this many RK4 steps (1 ms), OpenSim's every
#: SPHERICAL_OPENSIM_EVERY (10 ms).
SPHERICAL_MUJOCO_EVERY = 2
SPHERICAL_OPENSIM_EVERY = 20
#: phi is compared where the axis is at least this far from the pole, deg (at the pole phi has no
#: value; the axis difference covers those samples).
POLE_EXCLUSION_DEG = 1.0


@dataclass(frozen=True)
class SphericalCase:
    """One run of the two-angle knee: ``[initial]`` (deg, deg/s) and the damping c of theta and
    phi (N m s/rad); ``near_pole`` runs are judged on the shank's axis direction."""

    name: str
    title: str
    initial: Mapping[str, float]
    damping: float = 0.0
    near_pole: bool = False

    def overrides(self, duration: float = DURATION_S, dt: float = SPHERICAL_DT_S) -> list[str]:
        """The ``--set`` overrides of :data:`SPHERICAL_SCENARIO` for this run (``limbsim run``
        and ``limbsim export`` alike)."""
        out = [f"subject.segments={SPHERICAL_TABLE}", f"subject.mass_kg={SUBJECT.mass_kg!r}",
               f"subject.height_m={SUBJECT.height_m!r}",
               f"environment.gravity_m_s2={GRAVITY_M_S2!r}", f"simulation.dt_s={dt!r}",
               f"simulation.duration_s={duration!r}"]
        out += [f"initial.{k}={float(self.initial.get(k, 0.0))!r}" for k in SPHERICAL_INITIAL_KEYS]
        if self.damping:
            out += [f"joints.{j}.passive.c={self.damping!r}" for j in ("theta", "phi")]
        return out


SPHERICAL_INITIAL_KEYS = ("theta_deg", "phi_deg", "theta_vel_deg_s", "phi_vel_deg_s",
                          "spin_deg_s")
_SWING = {"theta_deg": 40.0, "phi_vel_deg_s": 60.0}
#: The two-angle knee's runs: the scenario's release, damped, spinning, and the two near the pole
#: of issue #21 (a planar swing through it; a tiny azimuthal rate that passes about 0.03 deg
#: from it, where phi races at some 10^4 deg/s).
SPHERICAL_CASES: tuple[SphericalCase, ...] = (
    SphericalCase("swing", "released at theta 40 deg, phidot 60 deg/s", _SWING),
    SphericalCase("damped", "the same, damping c 0.2 on theta and phi", _SWING, damping=0.2),
    SphericalCase("spin", "the same, spinning 300 deg/s about the shank's axis",
                  {**_SWING, "spin_deg_s": 300.0}),
    SphericalCase("pole-planar", "planar swing through the pole from theta 10 deg",
                  {"theta_deg": 10.0}, near_pole=True),
    SphericalCase("pole-near", "theta 10 deg, phidot 1 deg/s: passes ~0.03 deg from the pole",
                  {"theta_deg": 10.0, "phi_vel_deg_s": 1.0}, near_pole=True),
)


def spherical_knee() -> Any:
    """limbsim's rigid two-angle knee of the comparisons (:data:`SUBJECT`,
    :data:`SPHERICAL_TABLE`, :data:`GRAVITY_M_S2`)."""
    from limbsim.model.chain import build_spherical_knee

    return build_spherical_knee(SUBJECT, SPHERICAL_TABLE, GRAVITY_M_S2)


def spherical_case(name: str) -> SphericalCase:
    """The :class:`SphericalCase` called ``name``."""
    for case in SPHERICAL_CASES:
        if case.name == name:
            return case
    raise ValueError(f"unknown case {name!r}; cases: {', '.join(c.name for c in SPHERICAL_CASES)}")


def axis_of(theta: Array, phi: Array) -> Array:
    """Unit axes e = (sin th cos ph, sin th sin ph, -cos th), shape (n, 3), of angles in rad."""
    out: Array = np.column_stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi),
                                  -np.cos(theta)])
    return out


@dataclass(frozen=True)
class AxisTrajectory:
    """The shank's axis e (n, 3) and the mechanical energy T + V (J, up to a constant) at times
    ``t`` (s)."""

    t: Array
    e: Array
    energy: Array

    def every(self, k: int) -> AxisTrajectory:
        """Every ``k``-th sample."""
        return AxisTrajectory(self.t[::k], self.e[::k], self.energy[::k])

    @property
    def theta(self) -> Array:
        """Polar angle of the axis from the downward vertical, rad."""
        out: Array = np.arctan2(np.hypot(self.e[:, 0], self.e[:, 1]), -self.e[:, 2])
        return out

    @property
    def phi(self) -> Array:
        """Azimuth of the axis, rad, in (-pi, pi]."""
        out: Array = np.arctan2(self.e[:, 1], self.e[:, 0])
        return out


def axis_differences(ours: AxisTrajectory, theirs: AxisTrajectory) -> dict[str, float]:
    """max |dtheta|, max |dphi| (wrapped, where theta >= :data:`POLE_EXCLUSION_DEG`; NaN if
    nowhere) and max |de| over the common samples (rad), and the closest approach to the pole
    (deg)."""
    if not np.array_equal(ours.t, theirs.t):
        raise ValueError("the trajectories are not sampled at the same times")
    dphi = np.abs(np.angle(np.exp(1j * (theirs.phi - ours.phi))))
    away = ours.theta >= math.radians(POLE_EXCLUSION_DEG)
    return {"theta": float(np.abs(theirs.theta - ours.theta).max()),
            "phi": float(dphi[away].max()) if away.any() else math.nan,
            "axis": float(np.abs(theirs.e - ours.e).max()),
            "closest_deg": float(np.degrees(ours.theta.min()))}


def limbsim_spherical(case: SphericalCase, *, duration: float = DURATION_S,
                      dt: float = SPHERICAL_DT_S) -> tuple[AxisTrajectory, Any]:
    """limbsim's run of ``case`` (every step): its axis and T + V, and the :class:`Result`."""
    from limbsim.sim.simulation import run

    res = run(SPHERICAL_SCENARIO, case.overrides(duration, dt))
    if res.status != "completed":
        raise RuntimeError(f"limbsim run of {case.name} stopped: {res.message}")
    e = axis_of(np.radians(res["theta_deg"]), np.radians(res["phi_deg"]))
    return AxisTrajectory(res.t, e, res["kinetic_energy_j"] + res["potential_energy_j"]), res


def spherical_file(case: SphericalCase, fmt: str, folder: Any, *, duration: float = DURATION_S,
                   dt: float = SPHERICAL_DT_S) -> Any:
    """``limbsim export`` of ``case`` (the scenario with the case's overrides) into ``folder``:
    the file's path."""
    from pathlib import Path

    from limbsim.io.export.cli_export import export_file

    path = Path(folder) / f"{case.name}.{'osim' if fmt == 'osim' else 'xml'}"
    return export_file(SPHERICAL_SCENARIO, fmt, path, overrides=case.overrides(duration, dt)).path


# -- one De Groote muscle at the seated knee (issue #17) -------------------------------------------
#: The muscle runs' chain table, start (deg, at rest: the shank hanging, as in knee-extension), RK4
#: step (s), simulated time (s), OpenSim's accuracy, and OpenSim's states are compared every
#: MUSCLE_OPENSIM_EVERY RK4 steps (10 ms).
MUSCLE_TABLE = "winter"
MUSCLE_START_DEG = {"knee": 90.0}
MUSCLE_DT_S = 1e-4
MUSCLE_DURATION_S = 2.0
MUSCLE_OPENSIM_ACCURACY = 1e-12
MUSCLE_OPENSIM_EVERY = 100
#: The knee's passive moments in every muscle run (Davy & Audu 1987): they stop the extension
#: before the fiber shortens to nothing.
MUSCLE_PASSIVE: Mapping[str, Any] = {"knee": DAVY_AUDU_1987["knee"]}


def degroote_quadriceps(**fields: Any) -> Any:
    """The extensor of the muscle runs: knee-extension's quadriceps (Fmax 1800 N, l_opt 0.087 m
    at 60 deg, r 0.04 m) as a ``degroote-fregly-2016`` muscle with the identity recruitment
    (``linear``, threshold 0, saturation 1: excitation = stimulus), De Groote's activation
    (t_a 15 ms, t_d 60 ms, b 10); ``fields`` override.

    Every muscle of the runs keeps these activation constants: OpenSim 4.6's
    ``DeGrooteFregly2016Muscle`` latches those of the first one it evaluates in a process
    (``static const`` locals in its ``computeStateVariableDerivatives``: measured, a second muscle
    with other time constants in the same process runs with the first one's), and all the runs
    share one process."""
    from limbsim.model.muscles import Muscle

    base: dict[str, Any] = dict(name="quadriceps", joint="knee", direction=-1,
                                model="degroote-fregly-2016", fmax_n=1800.0,
                                optimal_fiber_length_m=0.087, optimal_angle_deg=60.0,
                                recruitment="linear", threshold=0.0, saturation=1.0)
    return Muscle(**{**base, **fields})


@dataclass(frozen=True)
class MuscleCase:
    """One run of the knee with one muscle: the muscle, its stimulus and a title."""

    name: str
    title: str
    muscle: Any
    stimulation: Any

    @property
    def chain(self) -> Chain:
        """The seated knee of :data:`MUSCLE_TABLE`."""
        return chain_of("knee", MUSCLE_TABLE)

    @property
    def q0_rad(self) -> Array:
        """The initial knee angle, rad."""
        return np.radians([MUSCLE_START_DEG["knee"]])

    @property
    def step_onset_s(self) -> float | None:
        """The time of the excitation's jump (a step after t = 0), or None."""
        st = self.stimulation
        return float(st.onset_s) if st.profile == "step" and st.onset_s > 0.0 else None


def _muscle_cases() -> tuple[MuscleCase, ...]:
    from limbsim.model.muscles import Stimulation

    return (
        MuscleCase("constant", "De Groote muscle: constant activation 0.3",
                   degroote_quadriceps(initial_activation=0.3),
                   Stimulation("step", amplitude=0.3, onset_s=0.0)),
        MuscleCase("step", "De Groote muscle: activation 0.05, excitation step to 0.8 at 0.5 s",
                   degroote_quadriceps(initial_activation=0.05),
                   Stimulation("step", amplitude=0.8, onset_s=0.5)),
        MuscleCase("geyer", "De Groote muscle: Geyer's moment arm r(q) (rho 1), trapezoid 0.8 "
                   "(0.5 s + 0.2, 0.6, 0.3 s)",
                   degroote_quadriceps(initial_activation=0.05, moment_arm="geyer", rho=1.0),
                   Stimulation("trapezoid", amplitude=0.8, onset_s=0.5, rise_s=0.2,
                               plateau_s=0.6, fall_s=0.3)),
        MuscleCase("polynomial", "De Groote muscle: the vasti's moment arm r(q) of Delp 1990 "
                   "(a quartic), trapezoid 0.8 (0.5 s + 0.2, 0.6, 0.3 s)",
                   degroote_quadriceps(initial_activation=0.05, moment_arm="delp-1990-vasti"),
                   Stimulation("trapezoid", amplitude=0.8, onset_s=0.5, rise_s=0.2,
                               plateau_s=0.6, fall_s=0.3)),
        # without fiber damping the fiber needs an activation that stays well above zero
        MuscleCase("elastic-tendon", "De Groote muscle on an elastic tendon (explicit, no fiber "
                   "damping): excitation 0.3, rising to 0.8 from 0.5 to 0.6 s",
                   degroote_quadriceps(initial_activation=0.3, tendon="degroote-fregly-2016",
                                       fiber_damping=0.0),
                   Stimulation("csv", times_s=np.array([0.0, 0.5, 0.6, 2.0]),
                               values=np.array([0.3, 0.3, 0.8, 0.8]))),
        MuscleCase("parallel-elastic", "De Groote muscle: with its parallel element, ramp to "
                   "0.6 (0.3 s + 0.4 s)",
                   degroote_quadriceps(initial_activation=0.05, parallel_elastic=True),
                   Stimulation("ramp", amplitude=0.6, onset_s=0.3, rise_s=0.4)),
    )


#: The muscle runs of issue #17: (a) constant activation (excitation = initial activation),
#: (b) a step of excitation, (c) Geyer's angle-dependent moment arm (an OpenSim ``Sine`` path
#: length) with a trapezoid, (d) the vasti's published moment-arm curve (an OpenSim
#: ``PolynomialFunction`` path length, the quartic's integral), (e) the parallel elastic element
#: with a ramp, (f) an elastic tendon (OpenSim's tendon curve, its force a state) with a 0.1 s
#: ramp of excitation.
MUSCLE_CASES: tuple[MuscleCase, ...] = _muscle_cases()


def muscle_case(name: str) -> MuscleCase:
    """The :class:`MuscleCase` called ``name``."""
    for case in MUSCLE_CASES:
        if case.name == name:
            return case
    raise ValueError(f"unknown case {name!r}; cases: {', '.join(c.name for c in MUSCLE_CASES)}")


@dataclass(frozen=True)
class MuscleTrajectory:
    """Knee angle q (rad), the muscle's force (N), normalized fiber length and activation at
    times ``t`` (s)."""

    t: Array
    q: Array
    force: Array
    fiber_length_norm: Array
    activation: Array

    def every(self, k: int) -> MuscleTrajectory:
        """Every ``k``-th sample."""
        return MuscleTrajectory(self.t[::k], self.q[::k], self.force[::k],
                                self.fiber_length_norm[::k], self.activation[::k])


def _muscle_run(case: MuscleCase, muscle: Any, stimulation: Any, start_deg: float,
                start_vel_deg_s: float, dt: float, duration: float) -> Any:
    from limbsim.sim.simulation import simulate

    res = simulate(case.chain, initial_deg={"knee": start_deg},
                   initial_vel_deg_s={"knee": start_vel_deg_s}, passive=MUSCLE_PASSIVE,
                   muscles=[(muscle, stimulation)], solver="rk4", dt=dt, duration=duration)
    if res.status != "completed":
        raise RuntimeError(f"limbsim run of muscle case {case.name} stopped: {res.message}")
    return res


def limbsim_muscle(case: MuscleCase, *, dt: float = MUSCLE_DT_S,
                   duration: float = MUSCLE_DURATION_S) -> MuscleTrajectory:
    """limbsim's RK4 run of ``case`` (every step). A step of excitation on the time grid keeps
    RK4's fourth order: the last stage of the step ending at the onset sees the stimulus from
    the left (:func:`limbsim.physics.kernels.step_rk4`)."""
    res = _muscle_run(case, case.muscle, case.stimulation, MUSCLE_START_DEG["knee"], 0.0, dt,
                      duration)
    q = np.radians(res["knee_deg"])
    t = np.arange(q.shape[0], dtype=np.float64) * dt
    return MuscleTrajectory(t, q, res["muscle_force_n"], res["fiber_length_norm"],
                            res["activation_a"])


def muscle_path(case: MuscleCase, q: Array) -> tuple[Array, Array]:
    """limbsim's fiber length l(q) (m) and its moment arm with the direction's sign,
    direction r(q) (m, what OpenSim's -dL/dq must be), at the knee angles ``q`` (rad)."""
    from limbsim.physics.terms import muscle as terms

    r = case.muscle.row(0)
    shape = terms.arm_shape(r)
    length = np.array([terms.fiber_length(r[terms.M_ARM_KIND], r[terms.M_DIR], shape,
                                          r[terms.M_RHO], r[terms.M_LOPT],
                                          r[terms.M_QOPT], x) for x in q])
    arm = np.array([r[terms.M_DIR] * terms.moment_arm(r[terms.M_ARM_KIND], shape, x)
                    for x in q])
    return length, arm
