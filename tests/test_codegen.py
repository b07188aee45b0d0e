"""The generated, unrolled right-hand sides against the chain's own loop-and-array mechanics.

limbsim.physics.generator.rhs_source writes M, V + G and the L D L^T solve out for each structure; here its
accelerations are checked against :meth:`limbsim.model.chain.Chain.accelerations` (closed-form loops
and :func:`limbsim.physics.dynamics.solve_spd`) at random states, with every joint moment of the
structure acting, and the three generated variants (with and without signals, and a batch's
wider structure whose extra terms are zero) are checked to give the same derivative. A first
run on an empty JIT cache compiles its result's kernels in a second process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from limbsim.model.chain import build_chain
from limbsim.model.muscles import Muscle, Stimulation
from limbsim.model.passive_sets import COURSE_ARM_PASSIVE_NORMAL, DAVY_AUDU_1987
from limbsim.model.subject import Subject
from limbsim.physics import codegen, generator
from limbsim.physics.model import KernelModel, StateLayout, Structure
from limbsim.sim.simulation import kernel_model

PD = {"kp": 40.0, "kd": 2.0, "offset_deg": 10.0, "amplitude_deg": 20.0, "frequency_hz": 0.7,
      "phase_deg": 30.0, "torque_limit_n_m": 15.0}


def _active(joints: tuple[str, ...]) -> dict:
    from types import SimpleNamespace

    return {j: SimpleNamespace(**PD) for j in joints}


def _model(kind: str) -> tuple:
    subject = Subject(70.0, 1.72)
    if kind == "arm":
        chain = build_chain("arm", subject, "course", 9.81)
        km = kernel_model(chain, joint_terms={"passive": COURSE_ARM_PASSIVE_NORMAL,
                                              "active": _active(("elbow",))})
    elif kind == "leg":  # off-axis foot (B != 0), coupled moments, PD at the hip
        chain = build_chain("leg", subject, "winter", 9.81)
        km = kernel_model(chain, joint_terms={"passive": DAVY_AUDU_1987,
                                              "active": _active(("hip",))},
                          coupled="riener-edrich-1999")
    else:  # the seated knee with an agonist and an antagonist, each on its own channel
        chain = build_chain("knee", subject, "winter", 9.81)
        km = kernel_model(chain, joint_terms={"passive": {"knee": DAVY_AUDU_1987["knee"]}},
                          muscles=[(Muscle(), Stimulation("step", amplitude=0.8)),
                                   (Muscle(name="flexor", direction=1.0, fmax_n=600.0),
                                    Stimulation("ramp", amplitude=0.5, rise_s=1.0))])
    return chain, km


def _state(chain, km: KernelModel, q, qd, structure: Structure | None = None) -> np.ndarray:
    layout = StateLayout.of(structure or Structure.of(km))
    x = layout.initial(chain.sigma, chain.base_rad, q, qd)
    for e in layout.entries:
        if e.name.endswith("_activation"):
            x[e.offset] = 0.4
    return x


@pytest.mark.parametrize("kind", ["arm", "leg", "knee"])
def test_generated_accelerations_equal_the_chain_mechanics(kind: str) -> None:
    """The joint moments the generated code reports (every torque signal but gravity's and the
    net) drive Chain.accelerations to the accelerations the generated code integrates."""
    chain, km = _model(kind)
    structure = Structure.of(km)
    compiled = codegen.kernels(structure)
    columns = generator.signal_columns(structure)
    moments = [i for i, c in enumerate(columns) if c.scope == "joint"
               and c.name.endswith("_torque_n_m") and c.name not in (
                   "gravity_torque_n_m", "net_torque_n_m", "muscle_torque_n_m")]
    muscles = [i for i, c in enumerate(columns) if c.name == "muscle_torque_n_m"]
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-1.2, 1.2, chain.n)
        qd = rng.uniform(-4.0, 4.0, chain.n)
        x = _state(chain, km, q, qd)
        dx, sig = np.empty_like(x), np.empty(len(columns))
        assert compiled.rhs_signals(0.37, x, km, sig, dx)
        tau = np.zeros(chain.n)
        for i in moments + muscles:
            tau[columns[i].at] += sig[i]
        assert np.any(tau != 0.0)
        theta, thetadot = x[:chain.n], x[chain.n:2 * chain.n]
        expected = chain.accelerations(theta, thetadot, chain.joint_jacobian().T @ tau)
        np.testing.assert_allclose(dx[chain.n:2 * chain.n], expected, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(dx[:chain.n], thetadot)


@pytest.mark.parametrize("kind", ["arm", "leg", "knee"])
def test_signals_and_a_wider_structure_give_the_same_derivative(kind: str) -> None:
    """With and without signals the derivative is the same, bit for bit; a batch's wider
    structure (every joint term at every joint, at zero) adds exact zeros to the same states."""
    chain, km = _model(kind)
    narrow = Structure.of(km)
    on = (True,) * chain.n
    wide_terms = dict(narrow.terms) | {"passive": (on, on), "active": on, "tone": on}
    wide = Structure(chain.n, tuple((t, wide_terms[t]) for t in
                                    ("passive", "active", "coupled", "muscle", "tone")
                                    if t in wide_terms))
    q, qd = np.full(chain.n, 0.3), np.full(chain.n, -0.8)
    x = _state(chain, km, q, qd)
    out = []
    for name in ("rhs", "rhs_signals"):
        dx = np.empty_like(x)
        args = (np.empty(len(generator.signal_columns(narrow))),) if name == "rhs_signals" else ()
        assert getattr(codegen.kernels(narrow), name)(0.21, x, km, *args, dx)
        out.append(dx)
    np.testing.assert_array_equal(out[0], out[1])
    xw = _state(chain, km, q, qd, wide)
    dxw = np.empty_like(xw)
    assert codegen.kernels(wide).rhs(0.21, xw, km, dxw)
    narrow_names = StateLayout.of(narrow).names
    wide_names = StateLayout.of(wide).names
    for i, name in enumerate(narrow_names):
        assert dxw[wide_names.index(name)] == pytest.approx(out[0][i], rel=1e-15, abs=0.0), name


COLD_RUN = """
import json, sys
import limbsim
from limbsim.physics import codegen
res = limbsim.run(limbsim.load_scenario("knee-pendulum", ["simulation.duration_s=0.5"]))
signals = [f.stats for m in codegen._loaded.values() for f in (m.joint_signals, m.energy_columns)]
print(json.dumps({"hits": sum(sum(s.cache_hits.values()) for s in signals),
                  "misses": sum(sum(s.cache_misses.values()) for s in signals),
                  "knee_deg": res["knee_deg"].tolist(),
                  "energy": res["total_energy_j"].tolist()}))
"""


def test_a_cold_run_compiles_its_columns_alongside_and_gives_the_same_result(tmp_path) -> None:
    """With an empty JIT cache the parent never compiles the columns' kernels itself: a forked
    child has compiled them into the cache while the parent integrated (codegen.
    compiling_alongside), and the parent loaded them. The columns equal a warm process's."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", COLD_RUN], env=env, capture_output=True,
                         text=True, check=True, timeout=300)
    cold = json.loads(out.stdout)
    assert cold["misses"] == 0 and cold["hits"] == 2, out.stderr
    import limbsim

    res = limbsim.run(limbsim.load_scenario("knee-pendulum", ["simulation.duration_s=0.5"]))
    assert cold["knee_deg"] == res["knee_deg"].tolist()
    assert cold["energy"] == res["total_energy_j"].tolist()
