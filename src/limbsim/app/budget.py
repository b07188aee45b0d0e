"""What one browser-app request may ask for: its body read as a scenario, and the simulation
budgets (steps and saved samples) that keep a request from holding the server.

``limbsim run`` has no such budget.
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

from limbsim.errors import InputError

if TYPE_CHECKING:
    from limbsim.model.scenario import Scenario

#: Largest number of integration steps (duration_s / dt_s) one request may ask for.
MAX_STEPS = 2_000_000
#: Largest number of saved samples (steps / save_every) one request may keep in memory.
MAX_SAVED_SAMPLES = 200_000
#: Wall time one request's adaptive integration may take, s (the fixed-step kernels are bounded
#: by MAX_STEPS: 2 million steps take well under a second).
TIME_BUDGET_S = 30.0
#: Largest request body, bytes (a scenario is a few kB; a csv stimulus is read from a file).
MAX_BODY_BYTES = 1_000_000


def run_within_budget(sc: Scenario) -> Any:
    """:func:`limbsim.sim.simulation.run` of ``sc`` for the browser app: a diverged run is a
    result (raise_on_divergence False), and an adaptive integration past
    :data:`TIME_BUDGET_S` is an :class:`InputError` on ``simulation.integrator``."""
    from limbsim.errors import OverBudget
    from limbsim.sim.simulation import run

    try:
        return run(sc, raise_on_divergence=False, time_budget_s=TIME_BUDGET_S)
    except OverBudget as exc:
        raise InputError(
            "simulation.integrator", sc.simulation.integrator,
            f"a run the browser app computes within {TIME_BUDGET_S:g} s",
            f"{exc}; use a fixed-step integrator (rk4), a shorter duration_s, or 'limbsim run', "
            "which has no budget") from None


def check_budget(sc: Scenario) -> None:
    """Refuse a run longer than :data:`MAX_STEPS` steps or :data:`MAX_SAVED_SAMPLES` samples.

    Raises
    ------
    InputError
        On ``simulation.dt_s`` (too many steps) or ``simulation.save_every`` (too many samples).
    """
    sim = sc.simulation
    steps = sim.n_steps
    if steps > MAX_STEPS:
        raise InputError(
            "simulation.dt_s", sim.dt_s,
            f"at most {MAX_STEPS:,} steps per request in the browser app (dt_s >= "
            f"{sim.duration_s / MAX_STEPS:.3g} s for duration_s = {sim.duration_s:g} s)",
            f"{sim.duration_s:g} s / {sim.dt_s:g} s is {steps:,} steps; raise dt_s, shorten "
            "duration_s, or use 'limbsim run', which has no budget")
    saved = steps // sim.save_every + 1
    if saved > MAX_SAVED_SAMPLES:
        need = math.ceil(steps / (MAX_SAVED_SAMPLES - 1))
        raise InputError(
            "simulation.save_every", sim.save_every,
            f"at most {MAX_SAVED_SAMPLES:,} saved samples per request (save_every >= {need} "
            f"for {steps:,} steps)",
            f"this run would keep {saved:,} samples")


def parse_body(data: Any) -> Any:
    """The request body as parsed JSON (a body sent without a JSON content type arrives raw)."""
    if isinstance(data, bytes | str):
        try:
            return json.loads(data)
        except (ValueError, UnicodeDecodeError) as exc:
            raise InputError("body", None, "a JSON object: a scenario", f"not JSON: {exc}") from None
    return data


def scenario_of(data: Any) -> Scenario:
    """A scenario from the body of a request (validated, budgets not checked)."""
    from limbsim.model.scenario import scenario_from_dict

    return scenario_from_dict(parse_body(data))


def validate(data: Any) -> Scenario:
    """A scenario from the body of a request, checked against the budgets."""
    sc = scenario_of(data)
    check_budget(sc)
    return sc
