"""Identification of a measured pendulum test: model families fitted by nonlinear least squares
and compared by BIC.

    limbsim fit pendulum DATA --height M --mass KG [--segments TABLE] [--model NAME | --fit LIST]
                              [--initial-deg DEG] [--release auto|first|S] [--json] [--out DIR]

The model is the ``knee-pendulum`` scenario (or ``--base``) with the subject replaced: the seated
knee, a shank + foot segment scaled from body mass and height, gravity and the passive moment
(DESIGN.md, :mod:`limbsim.physics.terms.passive`),

    D qdd = -m g d sin(theta) + k1 exp(-k2 (q - phi1)) - k3 exp(-k4 (phi2 - q)) - c qdot
            + tau_tone + tau_srs + tau_reflex,

released at rest at the release (the trace's first sample, or the one found after the leg was
held: :func:`limbsim.analysis.pendulum.find_release`). The families (:data:`FAMILIES`, all on
the base set's limits) differ in the terms they switch on and fit: ``passive`` (c, k1, k3),
``tone`` (c and the baseline torque of :mod:`limbsim.physics.terms.tone`), ``tone-srs`` (and
the short-range stiffness gain, :mod:`limbsim.physics.terms.srs`), ``reflex-velocity`` and
``reflex-force`` (tone, the SRS at its default gain, and the delayed stretch reflex's gains,
:mod:`limbsim.physics.terms.reflex`). ``auto`` fits them all and keeps the lowest BIC. In each,
the chosen parameters p are found by minimizing the sum of squared angle residuals over the m
samples of the trace (any sampling rate)

    S(p) = sum_i r_i(p)^2,   r_i = q_model(t_i; p) - q_data(t_i)   (deg),

with :func:`scipy.optimize.least_squares` (trust-region reflective with bounds; Branch, Coleman
& Li 1999, SIAM J Sci Comput 21:1-23). The model is the compiled batch simulator
(:class:`limbsim.sim.batch.Batch`, RK4 at ``dt`` = 1 ms); q_model(t_i) is the cubic Hermite
interpolant of the simulated angle q_k and velocity v_k between steps k and k + 1,

    q(t_k + s dt) = (2s^3 - 3s^2 + 1) q_k + (s^3 - 2s^2 + s) dt v_k
                    + (-2s^3 + 3s^2) q_{k+1} + (s^3 - s^2) dt v_{k+1},   0 <= s < 1,

so the data need not lie on the simulation grid (its error, at most dt^4 max|q^(4)| / 384, is
below 1e-6 deg).

Method
------
1. Starts: the base scenario's values and ``starts - 1`` Latin-hypercube points (McKay,
   Beckman & Conover 1979, Technometrics 21:239-245) of the start box of each parameter
   (log-uniform for the positive parameters, :data:`PARAMETERS`), all simulated in one batch
   call; the ``refine`` best by S(p) are refined.
2. Each refinement is a bounded least-squares run in scaled variables z = p / scale; its
   Jacobian is a central difference, dr/dz_i = (r(z + h e_i) - r(z - h e_i)) / 2h with
   h = 1e-5 max(1, |z_i|), computed as one batch call of 2p variants.
3. The best refinement is reported with standard errors from the Jacobian J (natural units) at
   the solution (Bates & Watts 1988, Nonlinear Regression Analysis and Its Applications,
   ch. 2; Seber & Wild 1989, Nonlinear Regression, sec. 2.1):

       sigma^2 = S(p^) / (m - p),   Cov(p^) = sigma^2 (J^T J)^-1,   se_i = sqrt(Cov_ii),

   valid for independent noise of constant variance and an interior optimum (a parameter at
   its bound is flagged). The RMS residual sqrt(S/m) should then be close to the noise level
   (compare ``noise_estimate_deg``, :func:`limbsim.analysis.pendulum.estimate_noise_deg`).

Parameters that can be fitted (``--fit``): c (N m s/rad), k1, k3 (N m), k2, k4 (1/rad, or 1/deg
with ``exponent_unit = "deg"``), phi1_deg, phi2_deg (deg), tone_n_m, srs_gain_per_rad and the
reflex gains (on a base scenario with those tables) and initial_deg (the release angle). The
passive family fits c, k1, k3: damping and the amplitudes of both exponential limits, with their
rates and angles kept at the base set's (Davy & Audu 1987 in ``knee-pendulum``). k1 and phi1 are
not identifiable together (k1 exp(-k2 (q - phi1)) = (k1 e^{k2 phi1}) e^{-k2 q} depends on them
only through that product), nor are k3 and phi2; asking for both is an error.

The release angle is fitted as well unless it is fixed (``--initial-deg DEG``): a measured
trace's start is known only to about its noise level, and an error there biases the other
parameters far beyond their standard errors (a release angle 0.19 deg off moved k1 by 8
standard errors on a synthetic 8 s trace with 0.5 deg noise, while fitting it costs a wider k1
interval, 0.14 instead of 0.03 N m). Its start value is the data's start angle as estimated by
:func:`limbsim.analysis.pendulum.pendulum_metrics` (the smoothed first sample).

Outputs (:meth:`PendulumFit.write`): ``fit.json`` (values, standard errors, units, correlation,
RMS residual, the pendulum metrics of data and fit), ``fitted_scenario.toml`` (the base scenario
with the subject and the fitted values: ``limbsim run`` it), ``fit_trace.csv`` (time_s,
data_deg, fit_deg, residual_deg) and ``fit.png`` (overlay and residuals).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import textwrap
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.errors import InputError


@dataclass(frozen=True)
class Parameter:
    """A fittable parameter of the pendulum model.

    Attributes
    ----------
    name
        As in ``--fit`` (the scenario key of ``[joints.knee.passive]``, or initial_deg).
    unit
        Unit of the value (the scenario's).
    lower, upper
        Default bounds of the fit.
    start_low, start_high
        The box the multi-start draws from.
    log
        Draw starts log-uniformly (positive parameters).
    scale
        Typical magnitude: the optimizer works in value / scale.
    meaning
        One line.
    """

    name: str
    unit: str
    lower: float
    upper: float
    start_low: float
    start_high: float
    log: bool
    scale: float
    meaning: str


#: The fittable parameters with their default bounds and start boxes.
PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    Parameter("c", "N m s/rad", 0.0, 20.0, 0.05, 5.0, True, 1.0, "viscous damping"),
    Parameter("k1", "N m", 0.0, 500.0, 0.5, 100.0, True, 10.0, "extension-limit amplitude"),
    Parameter("k2", "1/rad", 0.5, 60.0, 2.0, 30.0, True, 10.0, "extension-limit rate"),
    Parameter("k3", "N m", 0.0, 500.0, 0.5, 100.0, True, 10.0, "flexion-limit amplitude"),
    Parameter("k4", "1/rad", 0.5, 60.0, 2.0, 30.0, True, 10.0, "flexion-limit rate"),
    Parameter("phi1_deg", "deg", -30.0, 60.0, -10.0, 30.0, False, 10.0, "extension-limit angle"),
    Parameter("phi2_deg", "deg", 60.0, 200.0, 80.0, 150.0, False, 10.0, "flexion-limit angle"),
    Parameter("initial_deg", "deg", -30.0, 60.0, -10.0, 10.0, False, 10.0,
              "release angle (knee flexion at the trace's first sample)"),
    Parameter("tone_n_m", "N m", -30.0, 30.0, -5.0, 1.0, False, 1.0,
              "baseline (tone) torque, negative = extensor tone"),
    Parameter("srs_gain_per_rad", "1/rad", 0.0, 500.0, 5.0, 150.0, True, 10.0,
              "short-range stiffness per N m of tone"),
    Parameter("reflex_velocity_gain", "N m s/rad", 0.0, 20.0, 0.01, 2.0, True, 0.1,
              "stretch reflex gain on the delayed flexion speed"),
    Parameter("reflex_force_gain", "", 0.0, 20.0, 0.01, 3.0, True, 0.1,
              "stretch reflex gain on the delayed resistive torque"),
    Parameter("reflex_yank_gain", "s", 0.0, 2.0, 0.001, 0.2, True, 0.01,
              "stretch reflex gain on the rate of the resistive torque"),
    Parameter("offset_deg", "deg", -45.0, 45.0, -5.0, 5.0, False, 10.0,
              "angle offset of the data (a reclined thigh, a goniometer's zero)"),
)}
#: The batch field (term, joint, field) of each parameter of a term other than the passive one.
TERM_FIELDS = {"tone_n_m": ("tone", "knee", "torque_n_m"),
               "srs_gain_per_rad": ("srs", "knee", "gain_per_rad"),
               "reflex_velocity_gain": ("reflex", "knee", "velocity_gain"),
               "reflex_force_gain": ("reflex", "knee", "force_gain"),
               "reflex_yank_gain": ("reflex", "knee", "yank_gain")}


@dataclass(frozen=True)
class Family:
    """A model family of the pendulum test: the parameters it fits (the release angle is added
    unless fixed) and the terms it switches on, beside the base scenario's passive set."""

    name: str
    fit: tuple[str, ...]
    terms: dict[str, dict[str, float]]
    meaning: str


#: The model families (``--model``); ``auto`` fits each and keeps the lowest BIC.
FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("passive", ("c", "k1", "k3"), {},
           "damping and the base set's exponential limits (healthy, relaxed knee)"),
    Family("tone", ("c", "tone_n_m"), {"tone": {"torque_n_m": -1.0}},
           "the textbook model: damping and a baseline torque (De Groote et al. 2018 Fig 2B)"),
    Family("tone-srs", ("c", "tone_n_m", "srs_gain_per_rad"),
           {"tone": {"torque_n_m": -1.0}, "srs": {"gain_per_rad": 38.1972}},
           "damping, tone and its short-range stiffness (De Groote et al. 2018 Fig 2C)"),
    Family("reflex-velocity", ("c", "tone_n_m", "reflex_velocity_gain"),
           {"tone": {"torque_n_m": -1.0}, "srs": {"gain_per_rad": 38.1972},
            "reflex": {"velocity_gain": 0.1}},
           "damping, tone with its SRS, and a stretch reflex on the fibre velocity, delayed "
           "50 ms (De Groote et al. 2018, first hypothesis)"),
    Family("reflex-force", ("c", "tone_n_m", "reflex_force_gain", "reflex_yank_gain"),
           {"tone": {"torque_n_m": -1.0}, "srs": {"gain_per_rad": 38.1972},
            "reflex": {"force_gain": 0.5, "yank_gain": 0.02}},
           "damping, tone with its SRS, and a stretch reflex on the fibre force and yank, "
           "delayed 50 ms (De Groote et al. 2018, second hypothesis)"),
)}
#: The families ``auto`` compares.
AUTO = tuple(FAMILIES)
#: Parameters fitted by ``--model passive``.
DEFAULT_FIT = FAMILIES["passive"].fit
#: Default number of starts simulated, and of those refined by least squares.
DEFAULT_STARTS = 16
DEFAULT_REFINE = 3
#: Central-difference step of the Jacobian, relative, in scaled variables.
JACOBIAN_STEP = 1e-5
#: Largest number of residual evaluations of one refinement.
MAX_EVALUATIONS = 100


# --------------------------------------------------------------------------------------------
# The model at the data's times
# --------------------------------------------------------------------------------------------
class PendulumModel:
    """The knee pendulum of a scenario, simulated for many parameter vectors at once.

    Parameters
    ----------
    scenario
        A knee-model :class:`~limbsim.model.scenario.Scenario` (its subject and passive set are the
        base; its ``[simulation]`` is not used).
    time_s
        Data times, s; the first is the release.
    names
        The parameters that vary (keys of :data:`PARAMETERS`).
    initial_deg
        Release angle when ``initial_deg`` is not among ``names``.
    dt
        RK4 step, s.
    origin
        The release time, s (default: the first of ``time_s``; earlier when it was found
        between two samples).
    """

    def __init__(self, scenario: Any, time_s: np.ndarray, names: Sequence[str], *,
                 initial_deg: float, dt: float = 1e-3, origin: float | None = None) -> None:
        from limbsim.model.scenario import resolved_passive
        from limbsim.physics.terms.passive import RAD2DEG
        from limbsim.sim.batch import Batch

        self.batch = Batch.from_scenario(scenario)
        self.names = tuple(names)
        self.dt = float(dt)
        tau = np.asarray(time_s, dtype=float) - float(time_s[0] if origin is None else origin)
        self.nsteps = max(1, int(math.ceil(tau[-1] / self.dt - 1e-9)))
        self.duration = self.nsteps * self.dt
        k = np.minimum(np.floor(tau / self.dt).astype(np.int64), self.nsteps - 1)
        s = tau / self.dt - k
        self._k = k
        self._h = (2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2)
        self.initial_deg = float(initial_deg)
        passive = resolved_passive(scenario)["knee"]
        if passive is None:
            raise InputError("joints.knee.passive", None, "a passive knee moment in the base "
                             "scenario (e.g. preset = \"davy-audu-1987\")")
        self.exponent_factor = RAD2DEG if passive.exponent_unit == "deg" else 1.0
        knee = scenario.joints["knee"]
        self.base_values = {"c": passive.c, "k1": passive.k1, "k2": passive.k2, "k3": passive.k3,
                            "k4": passive.k4, "phi1_deg": passive.phi1_deg,
                            "phi2_deg": passive.phi2_deg, "initial_deg": self.initial_deg,
                            "offset_deg": 0.0}
        for name, (term, _, key) in TERM_FIELDS.items():
            table = getattr(knee, term, None)
            self.base_values[name] = float(getattr(table, key)) if table is not None else 0.0
        for name in self.names:
            term = TERM_FIELDS.get(name, ("",))[0]
            if term and getattr(knee, term, None) is None:
                raise InputError(f"joints.knee.{term}", None, f"a [{term}] table in the base "
                                 f"scenario to fit {name}")
        self.runs = 0
        self.variants = 0

    def angles(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Knee angle (deg) at the data times for each row of ``values`` (V, p), and the status
        of each run."""
        values = np.atleast_2d(np.asarray(values, dtype=float))
        V = values.shape[0]
        passive: dict[tuple[str, str], np.ndarray] = {}
        others: dict[tuple[str, str, str], np.ndarray] = {}
        initial = {"knee": np.full(V, self.initial_deg)}
        offset = np.zeros(V)
        for i, name in enumerate(self.names):
            v = values[:, i]
            if name == "initial_deg":
                initial = {"knee": v}
            elif name == "offset_deg":
                offset = v
            elif name in TERM_FIELDS:
                others[TERM_FIELDS[name]] = v
            elif name in ("phi1_deg", "phi2_deg"):
                passive[("knee", name[:4])] = np.radians(v)
            elif name in ("k2", "k4"):
                passive[("knee", name)] = v * self.exponent_factor
            else:
                passive[("knee", name)] = v
        res = self.batch.run(V, initial_deg=initial, passive=passive, joint_terms=others,
                             dt=self.dt, duration=self.duration, keep="every", save_every=1)
        self.runs += 1
        self.variants += V
        q = res.joint_angles_deg()[:, :, 0]
        w = res.joint_velocities_deg_s()[:, :, 0] * self.dt
        k = self._k
        h00, h10, h01, h11 = self._h
        out = h00 * q[:, k] + h10 * w[:, k] + h01 * q[:, k + 1] + h11 * w[:, k + 1]
        return out + offset[:, None], res.status


# --------------------------------------------------------------------------------------------
# The result
# --------------------------------------------------------------------------------------------
@dataclass
class PendulumFit:
    """A fitted pendulum test.

    Attributes
    ----------
    names, values, standard_errors, units
        Fitted parameters, their values, standard errors (see the module docstring) and units.
    lower, upper
        The bounds used.
    at_bound
        Names of parameters that ended on a bound (their standard errors are not meaningful).
    correlation
        (p, p) correlation matrix of the estimates.
    condition_number
        Of J^T J in scaled variables (large: poorly identifiable combination).
    rms_residual_deg, sigma_deg
        sqrt(S/m) and sqrt(S/(m - p)).
    noise_estimate_deg
        The data's white-noise level (:func:`limbsim.analysis.pendulum.estimate_noise_deg`).
    time_s, data_deg, fit_deg
        The trace and the fitted model at its times.
    data_metrics, fit_metrics
        :func:`limbsim.analysis.pendulum.pendulum_metrics` of data and fit (dicts; an ``error`` key if
        the trace does not define them).
    scenario
        The fitted :class:`~limbsim.model.scenario.Scenario` (subject, passive values, release angle,
        duration of the trace).
    starts
        Per refined start: the start values, the final cost S/2 and evaluations.
    evaluations, simulations
        Batch calls and simulated variants in total.
    initial_deg, initial_fitted
        The release angle used (fitted or fixed).
    wall_time_s
        Time of the whole fit.
    message
        The optimizer's message of the best refinement.
    subject
        mass_kg, height_m and segments of the subject.
    model
        The family fitted (:data:`FAMILIES`), or "custom" for a ``fit`` list.
    aic, bic
        Akaike's and Schwarz's criteria of this fit, m ln(S/m) + 2p and m ln(S/m) + p ln m.
    comparison
        One row per family fitted (:func:`_comparison`), when several were.
    release
        Where the fitted swing starts: its time in the trace's clock, the samples before it
        left out, and whether it was detected.
    """

    names: tuple[str, ...]
    values: dict[str, float]
    standard_errors: dict[str, float]
    units: dict[str, str]
    lower: dict[str, float]
    upper: dict[str, float]
    at_bound: tuple[str, ...]
    correlation: np.ndarray
    condition_number: float
    rms_residual_deg: float
    sigma_deg: float
    noise_estimate_deg: float
    time_s: np.ndarray
    data_deg: np.ndarray
    fit_deg: np.ndarray
    data_metrics: dict[str, Any]
    fit_metrics: dict[str, Any]
    scenario: Any
    starts: list[dict[str, Any]]
    evaluations: int
    simulations: int
    initial_deg: float
    initial_fitted: bool
    wall_time_s: float
    message: str
    subject: dict[str, Any] = field(default_factory=dict)
    model: str = "custom"
    aic: float = math.nan
    bic: float = math.nan
    comparison: list[dict[str, Any]] = field(default_factory=list)
    release: dict[str, Any] = field(default_factory=dict)

    @property
    def model_meaning(self) -> str:
        """What the fitted family is, in words."""
        return FAMILIES[self.model].meaning if self.model in FAMILIES else "the --fit list"

    @property
    def residual_deg(self) -> np.ndarray:
        """fit - data at the data times, deg."""
        return self.fit_deg - self.data_deg

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (``fit.json``)."""
        from limbsim.sim.result import _json_safe

        params = {n: {"value": self.values[n], "standard_error": self.standard_errors[n],
                      "unit": self.units[n], "lower": self.lower[n], "upper": self.upper[n],
                      "at_bound": n in self.at_bound, "meaning": PARAMETERS[n].meaning}
                  for n in self.names}
        out = {"model": self.model, "model_meaning": self.model_meaning, "subject": self.subject,
               "parameters": params,
               "initial_deg": {"value": self.initial_deg, "fitted": self.initial_fitted},
               "rms_residual_deg": self.rms_residual_deg, "sigma_deg": self.sigma_deg,
               "noise_estimate_deg": self.noise_estimate_deg, "samples": int(self.time_s.size),
               "degrees_of_freedom": int(self.time_s.size - len(self.names)),
               "correlation": self.correlation.tolist(),
               "condition_number": self.condition_number,
               "data_metrics": self.data_metrics, "fit_metrics": self.fit_metrics,
               "starts": self.starts, "evaluations": self.evaluations,
               "simulated_variants": self.simulations, "wall_time_s": self.wall_time_s,
               "message": self.message, "aic": self.aic, "bic": self.bic,
               "comparison": self.comparison, "release": self.release}
        result: dict[str, Any] = _json_safe(out)
        return result

    def scenario_toml(self) -> str:
        """The fitted scenario as TOML with a comment header (``limbsim run`` reads it)."""
        from limbsim.model.scenario import scenario_to_toml

        lines = [f"# limbsim fit pendulum, model {self.model}: the base scenario with the subject "
                 "and the fitted values",
                 f"# subject {self.subject.get('mass_kg')} kg, {self.subject.get('height_m')} m, "
                 f"table {self.subject.get('segments')}"]
        for n in self.names:
            lines.append(f"# {n} = {self.values[n]:.6g} +- {self.standard_errors[n]:.2g} "
                         f"{self.units[n]}" + (" (at its bound)" if n in self.at_bound else ""))
        lines.append(f"# RMS residual {self.rms_residual_deg:.4g} deg over "
                     f"{self.time_s.size} samples")
        return "\n".join(lines) + "\n" + scenario_to_toml(self.scenario)

    def figure(self) -> Any:
        """Overlay of data and fit, with the residuals below (a matplotlib Figure)."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(9.0, 6.0), layout="constrained")
        ax, axr = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
        t = self.time_s - self.time_s[0]
        ax.plot(t, self.data_deg, ".", ms=2.5, color="0.45", label="data")
        ax.plot(t, self.fit_deg, "-", lw=1.6, color="C0", label="fit")
        ax.set_ylabel("Knee flexion (deg)")
        text = ", ".join(f"{n} = {self.values[n]:.3g} +- {self.standard_errors[n]:.2g}"
                         + (f" {self.units[n]}" if self.units[n] else "") for n in self.names)
        ax.set_title("\n".join(textwrap.wrap(f"Pendulum test fit, model {self.model}: {text}",
                                              width=120)), fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
        axr.plot(t, self.residual_deg, ".", ms=2.0, color="C3")
        axr.axhline(0.0, color="0.3", lw=0.8)
        axr.set_ylabel("Fit - data (deg)")
        axr.set_xlabel("Time from release (s)")
        axr.set_title(f"RMS residual {self.rms_residual_deg:.3g} deg (noise estimate "
                      f"{self.noise_estimate_deg:.3g} deg)", fontsize=9)
        axr.grid(alpha=0.3)
        return fig

    def write(self, out_dir: str | Path, *, figure: bool = True) -> list[Path]:
        """Write fit.json, fitted_scenario.toml, fit_trace.csv and fit.png into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files = [out / "fit.json", out / "fitted_scenario.toml", out / "fit_trace.csv"]
        files[0].write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        files[1].write_text(self.scenario_toml())
        data = np.column_stack([self.time_s, self.data_deg, self.fit_deg, self.residual_deg])
        np.savetxt(files[2], data, delimiter=",", header="time_s,data_deg,fit_deg,residual_deg",
                   comments="", fmt="%.10g")
        if figure:
            fig = self.figure()
            fig.savefig(out / "fit.png", dpi=120)
            files.append(out / "fit.png")
        return files


# --------------------------------------------------------------------------------------------
# Fitting
# --------------------------------------------------------------------------------------------
def _check_names(fit: Sequence[str] | str) -> tuple[str, ...]:
    names = tuple(s.strip() for s in (fit.split(",") if isinstance(fit, str) else fit)
                  if s.strip())
    allowed = ", ".join(PARAMETERS)
    if not names:
        raise InputError("--fit", fit, f"a comma-separated list of {allowed}")
    for n in names:
        if n not in PARAMETERS:
            import difflib

            close = difflib.get_close_matches(n, list(PARAMETERS), n=1)
            raise InputError("--fit", n, allowed, f"did you mean {close[0]}?" if close else None)
    if len(set(names)) != len(names):
        raise InputError("--fit", ",".join(names), "each parameter once")
    for amp, angle in (("k1", "phi1_deg"), ("k3", "phi2_deg")):
        if amp in names and angle in names:
            raise InputError("--fit", ",".join(names), f"not both {amp} and {angle}",
                             f"{amp} exp(-k (q - phi)) depends on {amp} and {angle} only "
                             f"through {amp} e^(k phi): fit one of them")
    return names


def fit_pendulum(time_s: Sequence[float] | np.ndarray, knee_deg: Sequence[float] | np.ndarray,
                 *, mass_kg: float, height_m: float, segments: str = "winter",
                 model: str | None = None, fit: Sequence[str] | str | None = None,
                 base: Any = "knee-pendulum", initial_deg: float | None = None,
                 bounds: Mapping[str, tuple[float, float]] | None = None,
                 starts: int = DEFAULT_STARTS, refine: int = DEFAULT_REFINE, dt: float = 1e-3,
                 seed: int = 0, release: str | float = "auto", offset: bool = False,
                 thigh_deg: float | None = None, progress: bool = False) -> PendulumFit:
    """Fit a model of the pendulum test to a trace (see the module docstring).

    Parameters
    ----------
    time_s, knee_deg
        The trace: times (s, increasing, any rate; the first is the release) and knee flexion
        (deg, 0 = full extension, 90 = hanging), possibly noisy.
    mass_kg, height_m, segments
        The subject, replacing the base scenario's.
    model
        A family of :data:`FAMILIES` (``passive``, ``tone``, ``tone-srs``, ``reflex-velocity``,
        ``reflex-force``), or ``auto`` (the default): each family of :data:`AUTO` is fitted and
        the one of lowest BIC is returned, with the comparison of all in ``comparison``.
    fit
        Instead of a family: names of :data:`PARAMETERS` (a list or "c,k1,k3") fitted on the
        base scenario as it is (``model`` "custom").
    base
        The base scenario (a knee-model name, path or Scenario): its subject is replaced, and
        every family is fitted on its passive set.
    initial_deg
        None (default): the release angle is fitted too (it is added to ``fit``), starting from
        the data's estimated start angle. A number: the release angle is fixed there, unless
        ``initial_deg`` is in ``fit``, where it is the start value.
    bounds
        Per-parameter (lower, upper) replacing the defaults of :data:`PARAMETERS`.
    starts, refine
        Starts simulated (per family), and of those the best refined by least squares.
    dt
        RK4 step of the model, s.
    seed
        Seed of the Latin-hypercube starts.
    offset
        Fit an angle offset of the data too (``offset_deg``: data = model + offset): for a
        goniometer whose zero is off. The release angle is the model's.
    thigh_deg
        The thigh's angle above the horizontal during the test (a tilted seat; default: the
        base scenario's, 0 for ``knee-pendulum``): it moves the shank's hanging position to 90 +
        thigh_deg of flexion and the passive moments' operating range with it, which an offset
        of the data does not.
    release
        Where the swing starts: ``"auto"`` (default) detects it in a trace that begins while the
        leg is held (:func:`limbsim.analysis.pendulum.find_release`) and fits from there;
        ``"first"`` takes the first sample; a number is the release time, s (the samples before
        it are left out).
    progress
        Draw a progress bar on stderr.

    Raises
    ------
    InputError
        For a bad trace, subject, model, parameter list, bound or base scenario.
    """
    from limbsim.analysis.pendulum import check_trace, find_release, pendulum_metrics
    from limbsim.model.scenario import Scenario, load_scenario
    from limbsim.progress import Progress

    t_start = time.perf_counter()
    t, y = check_trace(time_s, knee_deg)
    t_trace = t[0]
    if release == "auto":
        cut, origin = find_release(t, y)
    elif release == "first":
        cut, origin = 0, float(t[0])
    elif isinstance(release, int | float) and t[0] <= release < t[-1]:
        cut, origin = int(np.searchsorted(t, release)), float(release)
    else:
        raise InputError("--release", release, f"auto, first, or a time from {t[0]:g} to "
                         f"{t[-1]:g} s")
    t, y = check_trace(t[cut:], y[cut:])
    if not isinstance(starts, int) or starts < 1:
        raise InputError("starts", starts, "an integer >= 1")
    if not isinstance(refine, int) or not 1 <= refine:
        raise InputError("refine", refine, "an integer >= 1")
    refine = min(refine, starts)
    if not (isinstance(dt, int | float) and 0 < dt <= 0.01):
        raise InputError("dt", dt, "0 < dt <= 0.01 s")
    if initial_deg is not None and not (isinstance(initial_deg, int | float)
                                        and math.isfinite(initial_deg)):
        raise InputError("--initial-deg", initial_deg, "a finite angle in deg")
    sc0 = base if isinstance(base, Scenario) else load_scenario(base)
    if sc0.model != "knee" or sc0.muscle is not None or sc0.muscles:
        raise InputError("--base", getattr(base, "model", base), "a knee-model scenario without a "
                         "muscle (the pendulum test), e.g. knee-pendulum")
    subject = {"mass_kg": float(mass_kg), "height_m": float(height_m), "segments": segments}
    if thigh_deg is not None:
        subject["thigh_deg"] = float(thigh_deg)
    if fit is not None:
        if model not in (None, "custom"):
            raise InputError("--model", model, "no model with --fit (the list is fitted on the "
                             "base scenario as it is)")
        plans = [("custom", _check_names(fit), _with_subject(sc0, subject, t, dt))]
    else:
        chosen = "auto" if model is None else model
        if chosen != "auto" and chosen not in FAMILIES:
            raise InputError("--model", chosen, f"auto or one of {', '.join(FAMILIES)}")
        plans = [(name, FAMILIES[name].fit, _family_scenario(sc0, FAMILIES[name], subject, t, dt))
                 for name in (AUTO if chosen == "auto" else (chosen,))]
    try:
        data_metrics: dict[str, Any] = pendulum_metrics(t, y).to_dict()
    except InputError as exc:
        data_metrics = {"error": str(exc)}
    start_angle = data_metrics.get("start_deg")
    release_deg = initial_deg if initial_deg is not None else (
        float(start_angle) if isinstance(start_angle, float) else float(y[0]))

    bar = Progress(refine * len(plans), "fit", unit="starts", enabled=progress)
    fits = []
    for name, names, sc in plans:
        if initial_deg is None and "initial_deg" not in names:
            names = names + ("initial_deg",)
        if offset and "offset_deg" not in names:
            names = names + ("offset_deg",)
        if t.size <= len(names):
            raise InputError("time_s", f"{t.size} samples",
                             f"more samples than parameters ({len(names)})")
        fits.append(_fit_one(name, sc, t, y, names, release_deg, bounds, starts, refine, dt,
                             seed, bar, origin))
    bar.close()
    for f in fits:
        f.data_metrics = data_metrics
        f.subject = subject
        try:
            f.fit_metrics = pendulum_metrics(t, f.fit_deg).to_dict()
        except InputError as exc:
            f.fit_metrics = {"error": str(exc)}
    comparison = _comparison(fits)
    best = min(fits, key=lambda f: f.bic)
    best.comparison = comparison
    best.evaluations = sum(f.evaluations for f in fits)  # of every family: the work done
    best.simulations = sum(f.simulations for f in fits)
    best.release = {"time_s": origin, "samples_left_out": cut,
                    "detected": release == "auto", "trace_start_s": float(t_trace)}
    best.wall_time_s = time.perf_counter() - t_start
    return best


def _with_subject(sc0: Any, subject: Mapping[str, Any], t: np.ndarray, dt: float,
                  knee: Mapping[str, Any] | None = None) -> Any:
    """The base scenario with the subject (and its ``thigh_deg``), a run as long as the trace,
    and (if given) the knee's joint tables replaced."""
    from limbsim.model.scenario import scenario_from_dict, scenario_to_dict

    d = scenario_to_dict(sc0)
    subject = dict(subject)
    thigh = subject.pop("thigh_deg", None)
    if thigh is not None:
        d["environment"] = {**d.get("environment", {}), "thigh_deg": float(thigh)}
    d["subject"] = {**d["subject"], **subject}
    if knee is not None:
        d["joints"]["knee"] = dict(knee)
    duration = float(t[-1] - t[0])
    d["simulation"] = {**d.get("simulation", {}), "duration_s": max(duration, dt), "dt_s": dt,
                       "integrator": "rk4", "save_every": 1, "settle": False}
    return scenario_from_dict(d)


def _family_scenario(sc0: Any, family: Family, subject: Mapping[str, Any], t: np.ndarray,
                     dt: float) -> Any:
    """The scenario a family is fitted on: the base's passive set, its values written out, and
    the family's terms at their start values."""
    from limbsim.model.scenario import resolved_passive

    passive = resolved_passive(sc0)["knee"]
    if passive is None:
        raise InputError("joints.knee.passive", None, "a passive knee moment in the base "
                         "scenario (e.g. preset = \"davy-audu-1987\")")
    knee: dict[str, Any] = {"passive": dataclasses.asdict(passive)}
    knee |= {term: dict(values) for term, values in family.terms.items()}
    return _with_subject(sc0, subject, t, dt, knee)


def _comparison(fits: Sequence[PendulumFit]) -> list[dict[str, Any]]:
    """One row per fitted family: parameters, RMS, AIC, BIC and the BIC above the best
    (Akaike 1974, IEEE TAC 19:716; Schwarz 1978, Ann Stat 6:461; for Gaussian residuals of
    constant variance, AIC = m ln(S/m) + 2p and BIC = m ln(S/m) + p ln m)."""
    best = min(f.bic for f in fits)
    return [{"model": f.model, "parameters": len(f.names), "rms_residual_deg": f.rms_residual_deg,
             "aic": f.aic, "bic": f.bic, "delta_bic": f.bic - best,
             "values": dict(f.values), "standard_errors": dict(f.standard_errors),
             "correlation": np.asarray(f.correlation).tolist(), "at_bound": list(f.at_bound)}
            for f in fits]


def _fit_one(family: str, sc: Any, t: np.ndarray, y: np.ndarray, names: tuple[str, ...],
             release_deg: float, bounds: Mapping[str, tuple[float, float]] | None, starts: int,
             refine: int, dt: float, seed: int, bar: Any, origin: float) -> PendulumFit:
    """Multi-start bounded least squares of ``names`` on scenario ``sc`` (one family), the
    model released at time ``origin`` (at or before the first sample)."""
    from scipy.optimize import least_squares
    from scipy.stats import qmc

    from limbsim.analysis.pendulum import estimate_noise_deg

    t_start = time.perf_counter()
    model = PendulumModel(sc, t, names, initial_deg=release_deg, dt=dt, origin=origin)
    lo, hi, scale = _bounds(names, bounds, model)
    base_vals = np.array([model.base_values[n] for n in names], dtype=float)
    x_base = np.clip(base_vals, lo, hi)
    unit_cube = qmc.LatinHypercube(d=len(names), seed=seed).random(max(starts - 1, 0))
    box_lo, box_hi, logs = _start_box(names, model, lo, hi)
    safe_lo, safe_hi = np.where(logs, box_lo, 1.0), np.where(logs, box_hi, 1.0)
    log_box = np.exp(np.log(safe_lo) + unit_cube * (np.log(safe_hi) - np.log(safe_lo)))
    box = np.where(logs, log_box, box_lo + unit_cube * (box_hi - box_lo))
    candidates = np.vstack([x_base[None], box])

    q, status = model.angles(candidates)
    with np.errstate(all="ignore"):
        costs = np.where(status == "completed", 0.5 * np.sum((q - y) ** 2, axis=1), np.inf)
    costs = np.where(np.isfinite(costs), costs, np.inf)
    order = np.argsort(costs, kind="stable")[:refine]

    cache: dict[bytes, np.ndarray] = {}

    def residual(z: np.ndarray) -> np.ndarray:
        key = z.tobytes()
        if key not in cache:
            qz, st = model.angles((z * scale)[None])
            r = qz[0] - y
            if st[0] != "completed" or not np.all(np.isfinite(r)):
                # a diverged trial: reject it with a large, finite residual
                r = np.where(np.isfinite(r), r, 0.0) + 1e3 * np.sign(np.nan_to_num(r) + 1e-300)
            if len(cache) > 64:
                cache.clear()
            cache[key] = r
        return cache[key].copy()

    def jacobian(z: np.ndarray) -> np.ndarray:
        p = z.size
        h = JACOBIAN_STEP * np.maximum(1.0, np.abs(z))
        trial = np.repeat(z[None], 2 * p, axis=0)
        trial[np.arange(p), np.arange(p)] += h
        trial[p + np.arange(p), np.arange(p)] -= h
        qz, _ = model.angles(trial * scale)
        jac = ((qz[:p] - qz[p:]) / (2.0 * h[:, None])).T
        return np.where(np.isfinite(jac), jac, 0.0)

    results = []
    for rank, idx in enumerate(order):
        z0 = np.clip(candidates[idx] / scale, lo / scale, hi / scale)
        calls = model.runs
        label = f"{family} start {rank + 1}/{len(order)}"
        bar.update(0, note=label)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)  # a trial's overflow is rejected
            sol = least_squares(residual, z0, jac=jacobian, bounds=(lo / scale, hi / scale),
                                method="trf", x_scale=1.0, max_nfev=MAX_EVALUATIONS,
                                callback=_reporter(bar, label))
        results.append({"start": {n: float(v) for n, v in zip(names, candidates[idx],
                                                               strict=True)},
                        "start_cost": float(costs[idx]), "cost": float(sol.cost),
                        "batch_calls": model.runs - calls, "message": str(sol.message),
                        "solution": sol})
        bar.update(1)
    best = min(results, key=lambda r: r["cost"])
    sol = best["solution"]
    z = np.asarray(sol.x, dtype=float)
    x = z * scale
    r = residual(z)
    m, p = r.size, len(names)
    J = jacobian(z) / scale  # dr/dp in natural units
    rss = float(r @ r)
    sigma2 = rss / (m - p)
    Jz = J * scale
    U, S, Vt = np.linalg.svd(Jz, full_matrices=False)
    cond = float((S[0] / S[-1]) ** 2) if S[-1] > 0 else math.inf
    if S[-1] > S[0] * 1e-12:
        cov_z = (Vt.T / S**2) @ Vt * sigma2
        cov = cov_z * np.outer(scale, scale)
        se = np.sqrt(np.diag(cov))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(se, se)
    else:
        se = np.full(p, math.inf)
        corr = np.full((p, p), math.nan)
    at_bound = tuple(n for n, v, a, b in zip(names, x, lo, hi, strict=True)
                     if (np.isfinite(a) and abs(v - a) <= 1e-6 * max(abs(a), scale[names.index(n)]))
                     or (np.isfinite(b) and abs(v - b) <= 1e-6 * max(abs(b), scale[names.index(n)])))
    values = {n: float(v) for n, v in zip(names, x, strict=True)}
    fitted = _fitted_scenario(sc, values, values.get("initial_deg", release_deg))
    for res in results:
        res.pop("solution")
    log_s = m * math.log(max(rss, 1e-300) / m)
    return PendulumFit(
        names=names, values=values,
        standard_errors={n: float(s) for n, s in zip(names, se, strict=True)},
        units={n: _unit(n, model) for n in names},
        lower={n: float(a) for n, a in zip(names, lo, strict=True)},
        upper={n: float(b) for n, b in zip(names, hi, strict=True)},
        at_bound=at_bound, correlation=np.asarray(corr), condition_number=cond,
        rms_residual_deg=math.sqrt(rss / m), sigma_deg=math.sqrt(sigma2),
        noise_estimate_deg=estimate_noise_deg(y), time_s=t, data_deg=y, fit_deg=r + y,
        data_metrics={}, fit_metrics={}, scenario=fitted, starts=results,
        evaluations=model.runs, simulations=model.variants,
        initial_deg=float(values.get("initial_deg", release_deg)),
        initial_fitted="initial_deg" in values, wall_time_s=time.perf_counter() - t_start,
        message=str(sol.message), model=family, aic=log_s + 2 * p, bic=log_s + p * math.log(m))


def _reporter(bar: Any, label: str) -> Callable[[Any], None]:
    """A least_squares callback showing the cost on the progress bar (scipy passes the
    OptimizeResult to a callback whose one parameter is named ``intermediate_result``)."""
    def report(intermediate_result: Any) -> None:
        bar.update(0, note=f"{label}, cost {intermediate_result.cost:.4g}")
    return report


def _unit(name: str, model: PendulumModel) -> str:
    if name in ("k2", "k4") and model.exponent_factor != 1.0:
        return "1/deg"
    return PARAMETERS[name].unit


def _bounds(names: Sequence[str], bounds: Mapping[str, tuple[float, float]] | None,
            model: PendulumModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lower and upper bounds and scales, in the scenario's units."""
    lo, hi, scale = [], [], []
    for n in names:
        par = PARAMETERS[n]
        factor = model.exponent_factor if n in ("k2", "k4") else 1.0
        a, b = par.lower / factor, par.upper / factor
        if bounds and n in bounds:
            try:
                a, b = (float(v) for v in bounds[n])
            except (TypeError, ValueError):
                raise InputError(f"bounds.{n}", bounds[n], "(lower, upper) numbers") from None
        if not a < b:
            raise InputError(f"bounds.{n}", (a, b), "lower < upper")
        lo.append(a)
        hi.append(b)
        scale.append(par.scale / factor)
    for n in (bounds or {}):
        if n not in names:
            raise InputError(f"bounds.{n}", bounds[n] if bounds else None,
                             "bounds of fitted parameters: " + ", ".join(names))
    return np.array(lo), np.array(hi), np.array(scale)


def _start_box(names: Sequence[str], model: PendulumModel, lo: np.ndarray, hi: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The multi-start box of each parameter, inside its bounds."""
    a, b, logs = [], [], []
    for i, n in enumerate(names):
        par = PARAMETERS[n]
        factor = model.exponent_factor if n in ("k2", "k4") else 1.0
        s_lo, s_hi = par.start_low / factor, par.start_high / factor
        if n == "initial_deg":
            s_lo, s_hi = model.initial_deg + par.start_low, model.initial_deg + par.start_high
        s_lo, s_hi = max(s_lo, lo[i]), min(s_hi, hi[i])
        if not s_lo < s_hi:
            s_lo, s_hi = lo[i], hi[i]
        use_log = par.log and s_lo > 0
        a.append(s_lo)
        b.append(s_hi)
        logs.append(use_log)
    return np.array(a), np.array(b), np.array(logs)


def _fitted_scenario(sc: Any, values: Mapping[str, float], initial_deg: float) -> Any:
    """The base scenario with the fitted passive values and release angle."""
    from limbsim.model.scenario import scenario_from_dict, scenario_to_dict

    d = scenario_to_dict(sc)
    knee = d["joints"]["knee"]
    for n, v in values.items():
        if n in TERM_FIELDS:
            term, _, key = TERM_FIELDS[n]
            knee[term][key] = float(v)
        elif n not in ("initial_deg", "offset_deg"):  # the offset is the data's, not the model's
            knee["passive"][n] = float(v)
    d["initial"]["knee_deg"] = float(initial_deg)
    d["description"] = "Pendulum test fitted by limbsim fit pendulum"
    return scenario_from_dict(d)


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
#: Metrics printed side by side for data and fit.
_SHOWN_METRICS = ("start_deg", "rest_deg", "first_flexion_peak_deg", "first_extension_peak_deg",
                  "relaxation_index", "damped_period_s", "number_of_oscillations",
                  "damping_ratio")


def cli_run(args: Any, t: np.ndarray, angle: np.ndarray) -> int:
    """``limbsim fit pendulum DATA --height M --mass KG ...`` of the trace (t, angle) read from
    DATA."""
    progress = sys.stderr.isatty() and not args.no_progress
    result = fit_pendulum(t, angle, mass_kg=args.mass, height_m=args.height,
                          segments=args.segments, model=args.model, fit=args.fit,
                          base=args.base, initial_deg=args.initial_deg, starts=args.starts,
                          release=_release_argument(args.release), offset=args.offset,
                          thigh_deg=args.thigh_deg,
                          progress=progress)
    files = result.write(args.out) if args.out else []
    if args.json:
        data = result.to_dict()
        data["files"] = [str(f) for f in files]
        sys.stdout.write(json.dumps(data, indent=2) + "\n")
        return 0
    _print_text(result, args.file, print)
    for f in files:
        print(f"wrote {f}")
    return 0


def _release_argument(text: str) -> str | float:
    """``--release``: auto, first, or a time in s."""
    if text in ("auto", "first"):
        return text
    try:
        return float(text)
    except ValueError:
        raise InputError("--release", text, "auto, first, or a time in s") from None


def _print_text(result: PendulumFit, source: str, out: Callable[[str], None]) -> None:
    s = result.subject
    out(f"pendulum fit of {source}: {result.time_s.size} samples over "
        f"{result.time_s[-1] - result.time_s[0]:.2f} s; subject {s['mass_kg']:g} kg, "
        f"{s['height_m']:g} m, table {s['segments']}")
    if len(result.comparison) > 1:
        w = max(len("model"), *(len(row["model"]) for row in result.comparison))
        out(f"{'model':<{w}} {'params':>6} {'RMS (deg)':>10} {'AIC':>10} {'BIC':>10} "
            f"{'dBIC':>8}")
        for row in result.comparison:
            mark = "  <- lowest BIC" if row["model"] == result.model else ""
            out(f"{row['model']:<{w}} {row['parameters']:>6} {row['rms_residual_deg']:>10.4g} "
                f"{row['aic']:>10.1f} {row['bic']:>10.1f} {row['delta_bic']:>8.1f}{mark}")
    out(f"model {result.model}: {result.model_meaning}")
    left = result.release.get("samples_left_out", 0)
    if left:
        how = "detected" if result.release.get("detected") else "given"
        out(f"release {how} at t = {result.release['time_s']:.4g} s: the {left} samples before "
            "it (the leg held) are left out")
    width = max(len(n) for n in result.names)
    for n in result.names:
        flag = "  (at its bound: the standard error is not meaningful)" if n in result.at_bound else ""
        out(f"  {n:<{width}} = {result.values[n]:.5g} +- {result.standard_errors[n]:.2g} "
            f"{result.units[n]}{flag}")
    if not result.initial_fitted:
        out(f"  release angle fixed at {result.initial_deg:.4g} deg (--initial-deg)")
    out(f"RMS residual {result.rms_residual_deg:.4g} deg (noise estimate "
        f"{result.noise_estimate_deg:.3g} deg); {len(result.starts)} start(s) refined, "
        f"{result.evaluations} batch simulations, {result.wall_time_s:.2f} s")
    if result.condition_number > 1e10:
        out(f"warning: J^T J is ill-conditioned ({result.condition_number:.2g}): some "
            "combination of the parameters is not identifiable from this trace")
    out(f"{'metric':<28} {'data':>10} {'fit':>10}")
    for key in _SHOWN_METRICS:
        a, b = result.data_metrics.get(key), result.fit_metrics.get(key)
        out(f"{key:<28} {_fmt(a):>10} {_fmt(b):>10}")


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return "-"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


__all__ = ["DEFAULT_FIT", "PARAMETERS", "Parameter", "PendulumFit", "PendulumModel", "cli_run",
           "fit_pendulum"]
