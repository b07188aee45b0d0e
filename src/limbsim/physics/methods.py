"""The integration methods as data: their names, orders and tableau, and the energy check's
bounds. The compiled kernels (:mod:`limbsim.physics.kernels`), the solvers
(:mod:`limbsim.sim.solvers`) and the scenario format all take them from here.

Fixed step (compiled): ``rk4``, the classical fourth-order Runge-Kutta method (the seed's
section 1.5), and ``semi-implicit-euler`` (v += a dt, then q += v dt: the course's arm program,
order 1, symplectic for conservative forces). Adaptive (scipy's solve_ivp on the compiled
right-hand side): ``DOP853``, ``Radau``, ``LSODA``.
"""

import numpy as np

FIXED_STEP = ("rk4", "semi-implicit-euler")
ADAPTIVE = ("DOP853", "Radau", "LSODA")
INTEGRATORS = FIXED_STEP + ADAPTIVE

#: Order of accuracy of each fixed-step method (tests check the observed order against it).
ORDER = {"rk4": 4, "semi-implicit-euler": 1}
#: Each fixed-step method's stability interval on the negative real axis, |lambda dt| (a first-
#: order state such as a tendon force: RK4's 2.785, explicit Euler's 2 for semi-implicit Euler).
STABLE_LAMBDA_DT = {"rk4": 2.785, "semi-implicit-euler": 2.0}

#: Allowed growth of the energy account, as a fraction of the model's energy scale (the sum of
#: its gravity constants plus the initial kinetic and elastic energy), before a run is declared
#: diverging. RK4 at 1 ms keeps the account to ~1e-9 of the scale; semi-implicit Euler
#: oscillates by O(dt) without drift.
ENERGY_GROWTH_TOL = 0.05
#: Check the energy account every this many steps (it costs about one right-hand side).
ENERGY_CHECK_EVERY = 16

#: The classical Runge-Kutta method as data: stage weights a (each stage uses the previous
#: stage's slope only, so its Butcher matrix is the diagonal below it) and weights b. The stage
#: times are t, t + dt/2, t + dt/2 and t_{k+1} (see limbsim.physics.kernels.step_rk4).
RK4_A = np.array([0.0, 0.5, 0.5, 1.0])
RK4_B = np.array([1.0, 2.0, 2.0, 1.0]) / 6.0
