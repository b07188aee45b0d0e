"""limbsim benchmarks, run by ``make bench``: one process, side by side, ratios reported.

Single run (issue: simulation): 10 s of the course arm (BW 70 kg, BH 1.72 m) with joint damping
c = 0.2/0.3/0.1 N m s/rad from joint angles 35/-15/-10 deg, RK4, dt 1 ms. Reports the first-call
time (JIT compile or load from the on-disk cache), the warm time per step, a fresh process's
first run (shows whether the cache spared it the compile), and MuJoCo's RK4 on the same model
(``mj_step`` loop) for comparison. These machines are noisy: each timing is the best of
``REPEATS`` and the ratio is computed within this one run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np

REPEATS = 7
DURATION_S = 10.0
DT_S = 1e-3
START_DEG = {"shoulder": 35.0, "elbow": -15.0, "wrist": -10.0}
DAMPING = {"shoulder": 0.2, "elbow": 0.3, "wrist": 0.1}


def _passive() -> dict[str, SimpleNamespace]:
    return {j: SimpleNamespace(c=c, k1=0.0, k2=0.0, k3=0.0, k4=0.0, phi1_deg=-1.0, phi2_deg=1.0,
                               exponent_unit="rad") for j, c in DAMPING.items()}


def _arm():
    from limbsim.model import build_chain
    from limbsim.subject import Subject

    return build_chain("arm", Subject(70.0, 1.72), "course", 9.81)


def bench_limbsim() -> dict[str, float]:
    from limbsim import solvers
    from limbsim.simulation import coupled_rows, initial_state, kernel_model, passive_rows

    chain = _arm()
    t0 = time.perf_counter()
    km = kernel_model(chain, passive_rows(chain, _passive()), np.zeros((3, 7)) + [0, 0, 0, 0, 0, 0,
                      np.inf], coupled_rows(chain))
    x0 = initial_state(chain, np.radians(list(START_DEG.values())), np.zeros(3))
    solvers.integrate(km, x0, dt=DT_S, duration=DURATION_S)
    first = time.perf_counter() - t0
    steps = int(round(DURATION_S / DT_S))
    best = min(solvers.integrate(km, x0, dt=DT_S, duration=DURATION_S).wall_time_s
               for _ in range(REPEATS))
    best_nosave = min(solvers.integrate(km, x0, dt=DT_S, duration=DURATION_S,
                                        save_every=steps).wall_time_s for _ in range(REPEATS))
    return {"first_call_s": first, "warm_ns_per_step": best / steps * 1e9,
            "warm_ns_per_step_final_state_only": best_nosave / steps * 1e9}


def bench_fresh_process() -> float:
    """Wall time of a fresh interpreter's first run (numba's disk cache should spare compiling)."""
    code = ("import time; t = time.perf_counter(); import sys; sys.path.insert(0, 'benchmarks'); "
            "import run; run.bench_limbsim(); print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def bench_mujoco() -> dict[str, float] | None:
    try:
        import mujoco
    except ImportError:
        return None
    from limbsim.export.mjcf import chain_to_mjcf

    chain = _arm()
    model = mujoco.MjModel.from_xml_string(chain_to_mjcf(chain, passive=_passive(), timestep=DT_S))
    data = mujoco.MjData(model)
    steps = int(round(DURATION_S / DT_S))
    best = np.inf
    for _ in range(REPEATS):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = np.radians(list(START_DEG.values()))
        t = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        best = min(best, time.perf_counter() - t)
    return {"mj_step_loop_ns_per_step": best / steps * 1e9}


def main() -> int:
    report: dict[str, object] = {"model": "course arm, damped, RK4 dt 1 ms, 10 s",
                                 "limbsim": bench_limbsim()}
    report["fresh_process_first_run_s"] = bench_fresh_process()
    mj = bench_mujoco()
    if mj is not None:
        report["mujoco"] = mj
        ls = report["limbsim"]["warm_ns_per_step"]  # type: ignore[index]
        report["ratio_mujoco_over_limbsim"] = mj["mj_step_loop_ns_per_step"] / ls
    print(json.dumps(report, indent=2))
    target = 400.0
    ns = report["limbsim"]["warm_ns_per_step"]  # type: ignore[index]
    print(f"limbsim RK4 arm: {ns:.0f} ns/step (target <= {target:.0f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
