"""The Wartenberg pendulum test of the default knee, and a stiffer one.

    python examples/pendulum_test.py
"""

import limbsim
from limbsim.analysis.pendulum import pendulum_metrics

for label, overrides in (("default", []), ("damping x3", ["joints.knee.passive.c=3.0"])):
    res = limbsim.run("knee-pendulum", overrides)
    m = pendulum_metrics(res.t, res["knee_deg"])
    print(f"{label}: first flexion peak {m.first_flexion_peak_deg:.1f} deg, "
          f"relaxation index {m.relaxation_index:.2f}")
