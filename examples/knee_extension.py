"""Run the built-in FES knee extension, then the same with closed-loop stimulation.

    python examples/knee_extension.py
"""

import limbsim

result = limbsim.run("knee-extension")
print(result.status, "- knee from", result["knee_deg"][0], "to", round(result["knee_deg"].min(), 1), "deg")
print("peak muscle force:", round(result["muscle_force_n"].max()), "N")

# the same muscle, now a PID on the knee angle chooses the stimulus to hold 30 deg of flexion
pid = limbsim.run("knee-extension", ["stimulation.profile=pid", "stimulation.target_deg=30",
                                     "stimulation.kp=2", "stimulation.ki=4", "stimulation.kd=0.2"])
print("PID: final knee angle", round(pid["knee_deg"][-1], 2), "deg; stimulus saturated",
      f"{100 * pid['stimulus_saturated'].mean():.0f}% of the time")
