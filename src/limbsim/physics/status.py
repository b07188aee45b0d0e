"""Status codes shared by the compiled kernels and :class:`limbsim.sim.result.Result`."""

OK, NONFINITE, ENERGY_GROWTH, SINGULAR, SETTLED = 0, 1, 2, 3, 4
