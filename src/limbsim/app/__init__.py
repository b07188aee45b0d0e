"""The browser app (``limbsim gui``): a JSON API and the plain HTML/JS page that drives it.

- :mod:`~limbsim.app.server`: starting uvicorn, warming the kernels up, opening the browser
- :mod:`~limbsim.app.api`: the FastAPI routes (``create_app``) and the API's contract
- :mod:`~limbsim.app.budget`: a request's body read as a scenario; the simulation budgets
- :mod:`~limbsim.app.answers`: the work behind each endpoint, usable without HTTP
- :mod:`~limbsim.app.payloads`: response models, error details, series encoding and downsampling
- ``web/``: the page (HTML, CSS, ES modules)

Its packages are the ``app`` extra (``pip install 'limbsim[app]'``).
"""

from limbsim._extras import require

require("fastapi", "the browser app (limbsim gui, limbsim.app)")

