"""limbsim: subject-specific human limb dynamics.

From a person's body mass and height, limbsim builds Lagrangian models of the arm
(shoulder-elbow-wrist), the leg (hip-knee-ankle) and the seated knee, and simulates them.

    >>> import limbsim
    >>> result = limbsim.run("knee-pendulum")          # a built-in scenario
    >>> result["knee_deg"][:3]                         # named arrays, units in the names
    >>> arm = limbsim.build_model("arm", limbsim.Subject(mass_kg=70, height_m=1.72), "course")

Everything is imported lazily, so ``import limbsim`` and ``limbsim --help`` stay fast; numba,
SymPy, matplotlib, scipy and FastAPI load only when a feature needs them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "Subject": "limbsim.model.subject",
    "InputError": "limbsim.errors",
    "LimbsimError": "limbsim.errors",
    "SimulationError": "limbsim.errors",
    "Chain": "limbsim.model.chain",
    "SphericalKnee": "limbsim.model.chain",
    "build_model": "limbsim.model.chain",
    "build_chain": "limbsim.model.chain",
    "Muscle": "limbsim.model.muscles",
    "Stimulation": "limbsim.model.muscles",
    "Result": "limbsim.sim.result",
    "Batch": "limbsim.sim.batch",
    "Scenario": "limbsim.model.scenario",
    "load_scenario": "limbsim.model.scenario",
    "run": "limbsim.sim.simulation",
    "simulate": "limbsim.sim.simulation",
}

__all__ = ["Batch", "Chain", "InputError", "LimbsimError", "Muscle", "Result", "Scenario",
           "SimulationError", "SphericalKnee", "Stimulation", "Subject", "build_chain",
           "build_model", "load_scenario", "run", "simulate"]

if TYPE_CHECKING:
    from limbsim.errors import InputError, LimbsimError, SimulationError
    from limbsim.model.chain import Chain, SphericalKnee, build_chain, build_model
    from limbsim.model.muscles import Muscle, Stimulation
    from limbsim.model.scenario import Scenario, load_scenario
    from limbsim.model.subject import Subject
    from limbsim.sim.batch import Batch
    from limbsim.sim.result import Result
    from limbsim.sim.simulation import run, simulate


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'limbsim' has no attribute {name!r}") from None
    return getattr(importlib.import_module(module), name)
