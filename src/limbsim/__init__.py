"""limbsim: subject-specific human limb dynamics.

From a person's body mass and height, limbsim builds Lagrangian models of the arm
(shoulder-elbow-wrist), the leg (hip-knee-ankle) and the seated knee, and simulates them.

    >>> from limbsim import Subject, build_model
    >>> arm = build_model("arm", Subject(mass_kg=70, height_m=1.72), table="course")

Heavy modules (SymPy, matplotlib, scipy, FastAPI) are imported only when used.
"""

from limbsim.errors import InputError, LimbsimError, SimulationError
from limbsim.model import Chain, SphericalKnee, build_model
from limbsim.subject import Subject

__all__ = ["Chain", "InputError", "LimbsimError", "SimulationError", "Subject", "SphericalKnee",
           "build_model"]
__version__ = "0.1.0"
