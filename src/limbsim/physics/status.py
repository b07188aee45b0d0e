"""Status codes shared by the compiled kernels and :class:`limbsim.sim.result.Result`."""

OK, NONFINITE, ENERGY_GROWTH, SINGULAR, SETTLED = 0, 1, 2, 3, 4
#: A batch lane that stopped early: :mod:`limbsim.sim.batch` reruns its variant by the scalar
#: kernel, whose status it then takes (never a final status).
RERUN = -1
