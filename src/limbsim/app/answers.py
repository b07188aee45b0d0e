"""The work behind the browser app's endpoints, as plain functions usable without HTTP: run a
scenario and pack the ``/api/simulate`` answer (series, limb geometry, summary, timings), the
model's matrix form, the trajectory CSV, the scenario form and the list of built-ins.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import threading
import time
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from limbsim.app.budget import Turn, run_within_budget, scenario_of, validate
from limbsim.app.payloads import DEFAULT_MAX_SAMPLES, Encoding, downsample_indices, encode_series

if TYPE_CHECKING:
    from limbsim.model.chain import Chain, SphericalKnee
    from limbsim.model.scenario import Scenario
    from limbsim.sim.result import Result

#: Set once a simulation has run in this process (the compiled kernels are loaded).
KERNELS_READY = threading.Event()


def build_model_of(sc: Scenario) -> Chain | SphericalKnee:
    """The model (chain or two-angle knee) that :func:`limbsim.sim.simulation.run` builds for ``sc``."""
    model: Chain | SphericalKnee = sc.to_model()
    return model


def geometry(sc: Scenario, result: Result, idx: np.ndarray, encoding: Encoding) -> dict[str, Any]:
    """What the page needs to draw the limb and M(q) at the sent samples ``idx``."""
    from limbsim.model.chain import Chain

    model = build_model_of(sc)
    segs = (model.segment,) if not isinstance(model, Chain) else model.segments
    seg_rows = [{"name": s.name, "length_m": s.length_m, "com_m": s.com_m,
                 "com_offset_m": s.com_offset_m, "mass_kg": s.mass_kg} for s in segs]
    if not isinstance(model, Chain):
        return _spherical_geometry(sc, model, seg_rows)
    q_deg = np.column_stack([result[f"{j}_deg"][idx] for j in model.joints])
    theta = model.segment_angles(np.radians(np.atleast_2d(q_deg)))
    out: dict[str, Any] = {
        "form": "chain",
        "segments": seg_rows,
        "base_rad": model.base_rad,
        "sigma": [float(s) for s in model.sigma],
        "segment_angles_rad": [encode_series(theta[:, i], encoding) for i in range(model.n)],
        "mass_matrix": {"A": model.A.tolist(), "B": model.B.tolist(),
                        "formula": "M_ii = A_ii; M_ij = M_ji = A_ij cos(theta_i - theta_j) + "
                                   "B_ij sin(theta_i - theta_j) (i < j), theta = "
                                   "segment_angles_rad"},
    }
    if model.kind in ("knee", "leg"):
        out.update(_leg_drawing(sc, model))
    return out


#: M(q) of the two-angle knee's two models, as the page computes it (see limb.js massMatrixAt).
SPHERICAL_FORMULAS = {
    False: "course two-angle knee (the seed's equations, J = m d^2 a point mass's azimuthal "
           "inertia), q = (theta, phi): M(q) = [[D, 0], [0, J sin^2 theta]]",
    True: "rigid shank on a ball joint (axisymmetric, D = I_t + m d^2 about the knee, I_a about "
          "its axis), q = (theta, phi, psi): M(q) = [[D, 0, 0], "
          "[0, D sin^2 theta + I_a cos^2 theta, I_a cos theta], [0, I_a cos theta, I_a]]",
}


def _spherical_geometry(sc: Scenario, model: SphericalKnee, seg_rows: list[dict[str, Any]]
                        ) -> dict[str, Any]:
    """The two-angle knee: the shank's axis e = (sin th cos ph, sin th sin ph, -cos th) from
    the run's theta_deg and phi_deg columns (x anterior, y lateral, z up), the COM at
    com_distance_m along it, the fixed thigh's length, and M(theta)'s constants."""
    from limbsim.model.anthropometry import segments

    rigid = bool(getattr(model, "rigid", False))
    seg = model.segment
    thigh = segments(sc.subject.segments, "leg", sc.to_subject())[0]
    return {"form": "spherical", "segments": seg_rows,
            "com_distance_m": float(getattr(model, "com_distance_m",
                                            math.hypot(seg.com_m, seg.com_offset_m))),
            "thigh_length_m": thigh.length_m,
            "mass_matrix": {"rigid": rigid, "D": float(model.D), "J": float(model.J),
                            "I_a": float(getattr(model, "axial_inertia_kg_m2", 0.0)),
                            "coordinates": ["theta", "phi", "psi"] if rigid else ["theta", "phi"],
                            "formula": SPHERICAL_FORMULAS[rigid]}}


def _leg_drawing(sc: Scenario, chain: Chain) -> dict[str, Any]:
    """How to draw the foot (and, for the seated knee, the fixed thigh's length).

    A foot segment's axis continues the shank (limbsim.model.anthropometry), so it is drawn as the
    triangle ankle - heel - toe instead: ``foot`` gives the segment index, the ankle's distance
    along that segment's axis from its proximal joint (0 for the leg's foot, the shank length for
    the knee's shank+foot), and heel and toe as (along, across) from the ankle, m, ``across``
    anterior positive when the limb hangs. The sole is FOOT_ANKLE_HEIGHT x BH below the ankle,
    the heel FOOT_ANKLE_FROM_HEEL of the foot length behind it.
    """
    from limbsim.model.anthropometry import FOOT_ANKLE_FROM_HEEL, FOOT_ANKLE_HEIGHT, segments

    thigh, _, foot = segments(sc.subject.segments, "leg", sc.to_subject())
    sole = FOOT_ANKLE_HEIGHT * sc.subject.height_m
    index = chain.n - 1
    out: dict[str, Any] = {"foot": {
        "segment": index,
        "ankle_along_m": 0.0 if chain.kind == "leg" else chain.segments[index].length_m,
        "heel": [sole, -FOOT_ANKLE_FROM_HEEL * foot.length_m],
        "toe": [sole, (1.0 - FOOT_ANKLE_FROM_HEEL) * foot.length_m]}}
    if chain.kind == "knee":
        out["thigh_length_m"] = thigh.length_m
    return out


def simulate_payload(data: Any, max_samples: int = DEFAULT_MAX_SAMPLES,
                     encoding: Encoding = "base64", turn: Turn | None = None) -> dict[str, Any]:
    """Validate ``data`` (unless it is a validated Scenario), run it within ``turn`` (see
    :func:`run_within_budget`), and build the ``/api/simulate`` answer (a JSON-able dict).

    Raises
    ------
    InputError
        An invalid scenario or one over the budgets.
    """
    from limbsim.io.outputs import analyse
    from limbsim.model.scenario import Scenario
    from limbsim.physics.terms import ENERGY, MOMENTS

    t0 = time.perf_counter()
    sc = data if isinstance(data, Scenario) else validate(data)
    t1 = time.perf_counter()
    result = run_within_budget(sc, turn)
    t2 = time.perf_counter()
    analyse(result)
    t3 = time.perf_counter()
    n = int(result.t.shape[0])
    idx = downsample_indices(n, max_samples)
    columns = {name: encode_series(values[idx], encoding) for name, values in result.columns.items()}
    payload: dict[str, Any] = {
        "status": result.status,
        "ok": result.ok,
        "message": result.message,
        "model": sc.model,
        "joints": list(result.joints),
        "encoding": encoding,
        "samples": {"sent": int(idx.shape[0]), "saved": n,
                    "stride": int(idx[1] - idx[0]) if idx.shape[0] > 1 else 1,
                    "max_samples": max_samples},
        "columns": columns,
        "moments": [(signal, label) for _, signal, label in MOMENTS],
        "energy": ENERGY,
        "geometry": geometry(sc, result, idx, encoding),
        "summary": result.summary(),
    }
    t4 = time.perf_counter()
    payload["timing_ms"] = {"validate": 1e3 * (t1 - t0), "simulate": 1e3 * (t2 - t1),
                            "analyse": 1e3 * (t3 - t2), "pack": 1e3 * (t4 - t3),
                            "total": 1e3 * (t4 - t0)}
    KERNELS_READY.set()
    return payload


def model_payload(data: Any) -> dict[str, Any]:
    """The ``/api/model`` answer: :func:`limbsim.analysis.matrix_form.to_dict` plus text and LaTeX."""
    from limbsim.analysis import matrix_form
    from limbsim.model.chain import Chain

    model = build_model_of(scenario_of(data))
    out = matrix_form.to_dict(model)
    if isinstance(model, Chain):
        out["mass_matrix"] = {"A": model.A.tolist(), "B": model.B.tolist()}
    out["text"] = matrix_form.render_text(model)
    out["latex"] = matrix_form.render_latex(model)
    return out


def csv_text(data: Any, turn: Turn | None = None) -> str:
    """The full-resolution trajectory CSV of the scenario ``data`` (as ``limbsim run`` writes
    it), run within ``turn`` (``data`` may be a validated Scenario)."""
    from limbsim.model.scenario import Scenario

    result = run_within_budget(data if isinstance(data, Scenario) else validate(data), turn)
    with tempfile.TemporaryDirectory(prefix="limbsim-csv-") as folder:
        path = result.write_csv(Path(folder) / "trajectory.csv")
        return path.read_text(encoding="utf-8")


def form_dict(sc: Scenario) -> dict[str, Any]:
    """``scenario_to_dict(sc)`` with each passive table's resolved values written out.

    The preset name stays (explicit keys override a preset), so the result is a valid scenario
    that runs exactly as ``sc`` and that a form can show value by value.
    """
    from limbsim.model.scenario import scenario_to_dict

    out = scenario_to_dict(sc)
    for joint, table in out.get("joints", {}).items():
        passive = sc.joints[joint].passive
        if passive is not None:
            table["passive"] = {**table["passive"], **dataclasses.asdict(passive.resolve(joint))}
    return out


@lru_cache(maxsize=1)
def scenario_index() -> tuple[dict[str, str], ...]:
    """The built-in scenarios as (name, model, description) dicts, sorted by name."""
    from limbsim.model.scenario import builtin_scenarios, builtin_toml

    rows = []
    for name, description in builtin_scenarios().items():
        model = str(tomllib.loads(builtin_toml(name)).get("model", ""))
        rows.append({"name": name, "model": model, "description": description})
    return tuple(rows)
