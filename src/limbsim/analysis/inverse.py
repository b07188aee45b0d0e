"""Inverse dynamics: the joint moments a measured or prescribed motion needs.

For joint angles q(t) of a chain (rad, clinical convention), the equations of motion in segment
angles theta (:mod:`limbsim.model.chain`) give the generalized forces Q = M(theta) theta'' +
V(theta, theta') + G(theta), and the joint moments follow from Q = J^T tau (J = dq/dtheta,
constant): tau_total = J^-T Q. It splits into

- the **inertial** part J^-T (M theta'' + V): accelerations and velocity products;
- the **gravity** part J^-T G: the moment that holds the limb against gravity (the opposite of
  the run's ``gravity_torque_n_m``);
- the **passive** part: the joint moments the model already applies at (q, q'), evaluated by the
  same compiled code as a forward run: a scenario's passive moments, its coupled passive
  moments and its tone (its PD tracking and muscles are what the joint moment stands for; its
  short-range stiffness and reflexes, which have states of their own, are refused).

The **joint moment** ``<joint>_moment_n_m`` is what muscles or actuators must add:
tau_total - passive (as OpenSim's InverseDynamicsTool reports it with the model's passive
forces included). A forward run driven by that moment retraces the motion.

From a sampled motion (:func:`inverse_dynamics_of_samples`) the angles are interpolated by a
quintic spline through every sample (scipy's ``make_interp_spline``, k = 5, not-a-knot ends)
and differentiated analytically: OpenSim's tool interpolates the coordinates by a quintic
GCV spline through the samples too, so the two agree away from the ends, where the splines'
end conditions differ. ``lowpass_hz`` first filters the angles with a zero-lag 4th-order
Butterworth low-pass (scipy's ``butter`` of order 2, applied forward and backward by
``filtfilt``; its design frequency corrected so that the double pass is -3 dB at the cutoff),
the usual treatment of noisy measured kinematics (Winter, *Biomechanics and Motor Control of
Human Movement*, 4th ed., 2009, ch. 2).

References
----------
- Winter DA (2009) Biomechanics and Motor Control of Human Movement, 4th ed. Wiley: ch. 2
  (filtering), ch. 5 (inverse dynamics of a planar chain).
- OpenSim 4 documentation, "How Inverse Dynamics Works" (InverseDynamicsTool: coordinates
  splined, generalized forces from the equations of motion).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from limbsim.errors import InputError
from limbsim.model.chain import Chain

Array = np.ndarray

#: The parts, in the order of the output's columns after the joint moments.
PARTS = ("inertial", "gravity", "passive")


def inverse_dynamics(chain: Chain, t: Array, q: Array, qd: Array, qdd: Array, *,
                     joint_terms: Mapping[str, Mapping[str, Any]] | None = None,
                     coupled: str = "none", coupled_fixed_deg: Mapping[str, float] | None = None
                     ) -> dict[str, Array]:
    """The joint moments of the motion q(t), q'(t), q''(t) (rad, rad/s, rad/s^2; (N, n)).

    ``joint_terms``: the joint terms the model applies (``{"passive": {joint: params}}``, as
    :func:`limbsim.sim.simulation.kernel_model` takes them; ``tone`` too), and ``coupled``
    with ``coupled_fixed_deg`` a coupled passive model; their moments are the passive part.
    Returns the columns ``time_s``, ``<joint>_moment_n_m`` for each joint, then
    ``<joint>_<part>_n_m`` for each part of :data:`PARTS` (N m)."""
    t = np.asarray(t, dtype=np.float64)
    q, qd, qdd = (np.asarray(a, dtype=np.float64).reshape(t.shape[0], chain.n)
                  for a in (q, qd, qdd))
    theta = chain.segment_angles(q)
    sigma = np.asarray(chain.sigma, dtype=np.float64)
    thd, thdd = np.cumsum(sigma * qd, axis=1), np.cumsum(sigma * qdd, axis=1)
    JT_inv = np.linalg.inv(chain.joint_jacobian().T)
    inertial, gravity = np.empty_like(q), np.empty_like(q)
    for k in range(t.shape[0]):
        V, G = chain.bias(theta[k], thd[k])
        inertial[k] = JT_inv @ (chain.mass_matrix(theta[k]) @ thdd[k] + V)
        gravity[k] = JT_inv @ G
    passive = _applied_moments(chain, t, q, qd, joint_terms or {}, coupled, coupled_fixed_deg)
    cols: dict[str, Array] = {"time_s": t}
    for j, joint in enumerate(chain.joints):
        cols[f"{joint}_moment_n_m"] = inertial[:, j] + gravity[:, j] - passive[:, j]
    for part, values in zip(PARTS, (inertial, gravity, passive), strict=True):
        for j, joint in enumerate(chain.joints):
            cols[f"{joint}_{part}_n_m"] = values[:, j]
    return cols


def _applied_moments(chain: Chain, t: Array, q: Array, qd: Array,
                     joint_terms: Mapping[str, Mapping[str, Any]], coupled: str,
                     coupled_fixed_deg: Mapping[str, float] | None) -> Array:
    """The joint moments the terms apply at (q, q'), (N, n): the forward run's net moment less
    its gravity moment, from the same compiled signals."""
    for name, per_joint in joint_terms.items():
        if name not in ("passive", "tone") and any(v is not None for v in per_joint.values()):
            joint = next(j for j, v in per_joint.items() if v is not None)
            raise InputError(f"joints.{joint}.{name}", "a table",
                             "no such table for inverse dynamics: passive, tone and coupled "
                             "passive moments only",
                             "a term with states of its own (short-range stiffness, reflexes) "
                             "or an actuator (PD) has no moment fixed by the motion alone")
    if not any(any(v is not None for v in m.values()) for m in joint_terms.values()) \
            and coupled == "none":
        return np.zeros_like(q)
    from limbsim.sim.result import build_columns
    from limbsim.sim.simulation import kernel_model, state_layout

    km = kernel_model(chain, joint_terms=joint_terms, coupled=coupled,
                      coupled_fixed_deg=coupled_fixed_deg)
    X = state_layout(chain, km).initial(chain.sigma, chain.base_rad, q, qd)
    cols = build_columns(km, chain.joints, (), t, X)
    return np.stack([cols[f"{j}_net_torque_n_m"] - cols[f"{j}_gravity_torque_n_m"]
                     for j in chain.joints], axis=1)


#: Winter's (2009) correction of a 2nd-order Butterworth run forward and backward: the double
#: pass is -3 dB where |H|^2 of one pass is 1/sqrt(2), tan(pi f/fs) = C tan(pi f_design/fs).
TWO_PASS_CORRECTION = (np.sqrt(2.0) - 1.0) ** 0.25


def scenario_terms(sc: Any) -> tuple[Chain, dict[str, Any]]:
    """The chain of a knee, arm or leg scenario and the keywords of its applied moments for
    :func:`inverse_dynamics` (``joint_terms`` with its passive, tone and other joint tables,
    ``coupled``, ``coupled_fixed_deg``): a joint table other than passive and tone is refused
    there."""
    from limbsim.sim.simulation import scenario_model

    chain, forces = scenario_model(sc)
    terms = {"passive": forces["passive"], **forces["joint_terms"]}
    return chain, {"joint_terms": terms, "coupled": forces["coupled"],
                   "coupled_fixed_deg": forces["coupled_fixed_deg"]}


def lowpass(t: Array, x: Array, cutoff_hz: float) -> Array:
    """Zero-lag 4th-order Butterworth low-pass of ``x`` (samples along axis 0) at a uniform
    rate: order 2 run forward and backward (``filtfilt``), designed at the frequency that puts
    the double pass's -3 dB point at ``cutoff_hz`` (:data:`TWO_PASS_CORRECTION`, with the
    bilinear transform's pre-warping)."""
    from scipy.signal import butter, filtfilt

    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-6, atol=0.0):
        raise InputError("lowpass_hz (--lowpass)", cutoff_hz, "a motion sampled at a uniform rate",
                         "the samples' intervals vary; resample the file first")
    if t.shape[0] < 10:
        raise InputError("motion", f"{t.shape[0]} samples", "at least 10 samples to low-pass")
    rate = 1.0 / dt[0]
    warped = np.tan(np.pi * cutoff_hz / rate) / TWO_PASS_CORRECTION if cutoff_hz > 0 else 0.0
    design = rate / np.pi * np.arctan(warped)
    limit = rate / np.pi * np.arctan(np.tan(np.pi * 0.49) * TWO_PASS_CORRECTION)
    if not (0.0 < cutoff_hz < 0.5 * rate and 0.0 < design < 0.49 * rate):
        raise InputError("lowpass_hz (--lowpass)", cutoff_hz,
                         f"0 < cutoff < {limit:.4g} Hz at this sampling rate ({rate:g} Hz)")
    b, a = butter(2, design / (0.5 * rate))
    return np.asarray(filtfilt(b, a, x, axis=0))


def inverse_dynamics_of_samples(chain: Chain, t: Array, q: Array, *,
                                joint_terms: Mapping[str, Mapping[str, Any]] | None = None,
                                coupled: str = "none",
                                coupled_fixed_deg: Mapping[str, float] | None = None,
                                lowpass_hz: float | None = None) -> dict[str, Array]:
    """:func:`inverse_dynamics` of sampled joint angles q (rad, (N, n)) at times t (s): a
    quintic spline through the samples (optionally low-passed first) gives q' and q''."""
    from scipy.interpolate import make_interp_spline

    t = np.asarray(t, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64).reshape(t.shape[0], chain.n)
    if t.shape[0] < 6:
        raise InputError("motion", f"{t.shape[0]} samples", "at least 6 samples (a quintic spline)")
    if not np.all(np.isfinite(q)):
        bad = int(np.argwhere(~np.isfinite(q))[0, 0])
        raise InputError("motion", f"a non-finite angle at t = {t[bad]:g} s",
                         "finite angles at every sample")
    if lowpass_hz is not None:
        q = lowpass(t, q, lowpass_hz)
    spline = make_interp_spline(t, q, k=5, axis=0)
    return inverse_dynamics(chain, t, q, spline(t, 1), spline(t, 2), joint_terms=joint_terms,
                            coupled=coupled, coupled_fixed_deg=coupled_fixed_deg)


__all__ = ["PARTS", "TWO_PASS_CORRECTION", "inverse_dynamics", "inverse_dynamics_of_samples",
           "lowpass", "scenario_terms"]
