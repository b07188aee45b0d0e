"""The generated, unrolled right-hand sides against the chain's own loop-and-array mechanics.

limbsim.physics.rhs.rhs_source writes M, V + G and the L D L^T solve out for each structure; here its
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
from dataclasses import replace

import numpy as np
import pytest

from limbsim.model.chain import build_chain
from limbsim.model.passive_sets import COURSE_ARM_PASSIVE_NORMAL, DAVY_AUDU_1987
from limbsim.model.subject import Subject
from limbsim.physics import codegen
from limbsim.physics.muscle import Muscle, Stimulation
from limbsim.physics.rhs import WS_ACTIVE, WS_COUPLED, WS_DAMPING, WS_ELASTIC, WS_MUSCLE, Structure, workspace
from limbsim.sim.simulation import active_rows, coupled_rows, initial_state, kernel_model, passive_rows

PD = {"kp": 40.0, "kd": 2.0, "offset_deg": 10.0, "amplitude_deg": 20.0, "frequency_hz": 0.7,
      "phase_deg": 30.0, "torque_limit_n_m": 15.0}


def _active(joints: tuple[str, ...]) -> dict:
    from types import SimpleNamespace

    return {j: SimpleNamespace(**PD) for j in joints}


def _model(kind: str) -> tuple:
    subject = Subject(70.0, 1.72)
    if kind == "arm":
        chain = build_chain("arm", subject, "course", 9.81)
        km = kernel_model(chain, passive_rows(chain, COURSE_ARM_PASSIVE_NORMAL),
                          active_rows(chain, _active(("elbow",))), coupled_rows(chain))
    elif kind == "leg":  # off-axis foot (B != 0), coupled moments, PD at the hip
        chain = build_chain("leg", subject, "winter", 9.81)
        km = kernel_model(chain, passive_rows(chain, DAVY_AUDU_1987),
                          active_rows(chain, _active(("hip",))),
                          coupled_rows(chain, "riener-edrich-1999"))
    else:  # the seated knee with a stimulated muscle
        chain = build_chain("knee", subject, "winter", 9.81)
        km = kernel_model(chain, passive_rows(chain, {"knee": DAVY_AUDU_1987["knee"]}),
                          active_rows(chain, None), coupled_rows(chain), Muscle(),
                          Stimulation("step", amplitude=0.8))
    return chain, km


@pytest.mark.parametrize("kind", ["arm", "leg", "knee"])
def test_generated_accelerations_equal_the_chain_mechanics(kind: str) -> None:
    chain, km = _model(kind)
    compiled = codegen.kernels_for(km)
    rng = np.random.default_rng(3)
    ws = workspace(chain.n)
    for _ in range(20):
        q = rng.uniform(-1.2, 1.2, chain.n)
        qd = rng.uniform(-4.0, 4.0, chain.n)
        x = initial_state(chain, q, qd, activation=0.4)
        dx = np.empty_like(x)
        assert compiled.rhs_signals(0.37, x, km, ws, dx)
        tau = ws[WS_ELASTIC] + ws[WS_DAMPING] + ws[WS_ACTIVE] + ws[WS_COUPLED] + ws[WS_MUSCLE]
        assert np.any(tau != 0.0)
        theta, thetadot = x[:chain.n], x[chain.n:2 * chain.n]
        expected = chain.accelerations(theta, thetadot, chain.joint_jacobian().T @ tau)
        np.testing.assert_allclose(dx[chain.n:2 * chain.n], expected, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(dx[:chain.n], thetadot)


@pytest.mark.parametrize("kind", ["arm", "leg", "knee"])
def test_signals_and_a_wider_structure_give_the_same_derivative(kind: str) -> None:
    chain, km = _model(kind)
    narrow = Structure.of(km)
    wide = replace(narrow, elastic=(True,) * chain.n, damping=(True,) * chain.n,
                   pd=(True,) * chain.n)
    x = initial_state(chain, np.full(chain.n, 0.3), np.full(chain.n, -0.8), activation=0.2)
    out = []
    for structure, name in ((narrow, "rhs"), (narrow, "rhs_signals"), (wide, "rhs")):
        dx = np.empty_like(x)
        assert getattr(codegen.kernels(structure), name)(0.21, x, km, workspace(chain.n), dx)
        out.append(dx)
    np.testing.assert_array_equal(out[0], out[1])
    np.testing.assert_allclose(out[0], out[2], rtol=1e-15, atol=0.0)


COLD_RUN = """
import json, sys
import limbsim
from limbsim.physics import codegen
from limbsim.sim.result import energy_signals
res = limbsim.run(limbsim.load_scenario("knee-pendulum", ["simulation.duration_s=0.5"]))
signals = [m.joint_signals.stats for m in codegen._loaded.values()] + [energy_signals.stats]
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
