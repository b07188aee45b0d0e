"""Figures and animation of results, drawn from a run's named columns (matplotlib only here).

- :mod:`~limbsim.views.draw`: which figures a run gets by model kind; drawing and writing them
- :mod:`~limbsim.views.knee`, :mod:`~limbsim.views.chain`, :mod:`~limbsim.views.spherical`,
  :mod:`~limbsim.views.energy`, :mod:`~limbsim.views.pendulum`: one family of figures each
- :mod:`~limbsim.views.style`: the palette and helpers every figure shares
- :mod:`~limbsim.views.saved`: re-drawing a saved run folder (``limbsim plot``)
- :mod:`~limbsim.views.animation`: the stick-figure animation
"""
