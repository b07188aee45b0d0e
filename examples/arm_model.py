"""Build the course's arm model for a subject, read its constants and simulate a passive drop.

    python examples/arm_model.py
"""

import numpy as np

import limbsim

subject = limbsim.Subject(mass_kg=70, height_m=1.72)
arm = limbsim.build_chain("arm", subject, "course", gravity_m_s2=9.81)
K11, G1 = arm.A[0, 0], arm.Gs[0]
print(f"K11 = {K11:.3f} kg m^2, G1 = {G1:.2f} N m")  # the seed's 0.185 and 6.95

q = np.radians([35.0, 20.0, 10.0])  # shoulder, elbow, wrist joint angles
print("M(q) =\n", arm.mass_matrix(arm.segment_angles(q)).round(4))

res = limbsim.simulate(arm, initial_deg={"shoulder": 35, "elbow": 20, "wrist": 10}, duration=5.0)
energy = res["kinetic_energy_j"] + res["potential_energy_j"]
print("no damping: energy drift over 5 s", f"{np.ptp(energy):.2e} J")
