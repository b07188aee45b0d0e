"""The browser app (``limbsim gui``): a FastAPI JSON API and the page that drives it.

Start it with ``limbsim gui [--host 127.0.0.1] [--port 8050] [--open]`` (or :func:`serve`). The
app has no authentication: it binds to the loopback interface by default.

JSON API (the OpenAPI schema is at ``/openapi.json``, interactive docs at ``/docs``):

==========================  ======================================================================
``GET  /api/health``        ``{"status": "ok", "version", "kernels_ready"}``
``GET  /api/scenarios``     the built-in scenarios (name, model, description) and the choices a
                            form needs (models and their joints, segment tables, integrators,
                            limits)
``GET  /api/scenarios/{n}`` one built-in: ``scenario`` (as in its TOML), ``form`` (the same with
                            every passive preset's values written out, for editing) and ``toml``
``POST /api/simulate``      body: a scenario in the schema of the TOML files (as JSON). Returns
                            status, message, the time series (downsampled, see below), the limb
                            geometry with the segment angles and the mass-matrix constants, the
                            run's summary and ``timing_ms`` (the server's compute time)
``POST /api/model``         body: a scenario (only model, subject and environment matter).
                            Returns segments, named constants, matrix form (as
                            :func:`limbsim.analysis.matrix_form.to_dict`) plus its ``text`` and ``latex``
``POST /api/csv``           body: a scenario. The full-resolution ``trajectory.csv`` of the run
``POST /api/toml``          body: a scenario. The scenario as a TOML file (validated)
==========================  ======================================================================

Errors. Every invalid input is answered with status 422 (404 for an unknown built-in name) and
``{"detail": {"field", "value", "allowed", "hint", "message"}}``: ``field`` is the dotted
scenario key (``joints.knee.passive.c``, ``subject.height_m``) or ``body`` / ``query.<name>``
for a malformed request. A request whose run would take more than :data:`MAX_STEPS` steps
(duration_s / dt_s), or keep more than :data:`MAX_SAVED_SAMPLES` samples (steps / save_every),
is refused the same way, naming ``simulation.dt_s`` or ``simulation.save_every``; ``limbsim
run`` has no such budget.

Downsampling. ``/api/simulate`` sends at most ``max_samples`` samples per series (query
parameter, default :data:`DEFAULT_MAX_SAMPLES` = 2000): every ``stride``-th saved sample,
``stride = ceil((saved - 1) / (max_samples - 1))``, with the first and the last sample always
kept. The samples are real states of the run (no averaging), so the animation, the charts and
M(q) all show the same instants; the page interpolates linearly between them. (A peak narrower
than a stride, 6 ms for a 10 s run at dt 1 ms, can look a little lower than in the CSV.) The
full-resolution data is ``POST /api/csv`` (the run is repeated; runs are deterministic).

Encoding. With ``encoding=base64`` (the default, used by the page) every series is a base64
string of little-endian float64 values (``new Float64Array(bytes.buffer)`` in JavaScript,
``numpy.frombuffer(base64.b64decode(s), "<f8")`` in Python): this keeps the 5 s arm run at
about 20 ms of server time, where formatting 60 000 numbers as JSON text would take longer than
the simulation. ``encoding=json`` gives plain number lists (non-finite values as null).

Mass matrix. For a chain the response's ``geometry`` holds the segment angles theta_i (rad, from
the downward vertical, counter-clockwise anterior) of every sent sample and the constants A, B
of :mod:`limbsim.physics.dynamics`; the page computes M(theta) = [A_ij cos(theta_i - theta_j) +
B_ij sin(theta_i - theta_j)] (M_ii = A_ii) at the displayed time, so M is not sent per sample.
The two-angle knee gets D and J (M = diag(D, J sin^2 theta)).

The page (``limbsim/web/``: plain HTML, CSS and ES modules, no build step) is served at ``/``
and ``/static/``; plotly.js comes from the installed ``plotly`` package at
``/vendor/plotly.min.js``; nothing is loaded from the network.

Concurrency. Simulations run in FastAPI's thread pool (the endpoints are synchronous functions),
so the event loop keeps accepting and answering requests (``/api/health`` among them) while runs
are computed. At most :data:`MAX_CONCURRENT_RUNS` requests compute at once (validation,
simulation, packing, JSON encoding); the others wait on a semaphore, which holds neither Python's
global interpreter lock nor memory: fifty queued requests then cost what a few cost, instead of
fifty runs of up to :data:`MAX_SAVED_SAMPLES` samples in memory and fifty threads competing for
the lock with the event loop. ``timing_ms.queue`` is the wait for a turn.
"""

from __future__ import annotations

import base64
import dataclasses
import errno
import json
import math
import os
import socket
import sys
import tempfile
import threading
import time
import tomllib
import webbrowser
from collections.abc import Callable, Mapping
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from fastapi import Body, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, Field

from limbsim import __version__
from limbsim.errors import InputError, LimbsimError

if TYPE_CHECKING:
    from limbsim.model.chain import Chain, SphericalKnee
    from limbsim.model.scenario import Scenario
    from limbsim.sim.result import Result

#: Largest number of integration steps (duration_s / dt_s) one request may ask for.
MAX_STEPS = 2_000_000
#: Largest number of saved samples (steps / save_every) one request may keep in memory.
MAX_SAVED_SAMPLES = 200_000
#: Samples per series that ``/api/simulate`` sends unless ``max_samples`` says otherwise.
DEFAULT_MAX_SAMPLES = 2000
#: Largest ``max_samples`` a request may ask for.
MAX_SAMPLES_LIMIT = 50_000
#: Simulations computing at the same time (the rest of the thread pool waits for a turn).
MAX_CONCURRENT_RUNS = max(1, min(4, os.cpu_count() or 1))

_RUNS = threading.BoundedSemaphore(MAX_CONCURRENT_RUNS)

Encoding = Literal["base64", "json"]
#: A request body holding a scenario (its schema is put into the OpenAPI document by hand).
ScenarioBody = Annotated[Any, Body()]

_WEB = Path(str(resources.files("limbsim.app") / "web"))


# --------------------------------------------------------------------------------------------
# Response models (the OpenAPI schema; the simulate endpoint writes its JSON itself)
# --------------------------------------------------------------------------------------------
class ErrorDetail(BaseModel):
    """What was wrong with a request."""

    field: str = Field(description="Dotted scenario key, or 'body' / 'query.<name>'.")
    value: Any = Field(description="The value given (a string when it is not plain JSON).")
    allowed: str = Field(description="What would be accepted, in words.")
    hint: str | None = Field(None, description="A suggestion, e.g. that 172 looks like cm.")
    message: str = Field(description="One line for a person: field, value, allowed, hint.")


class ErrorResponse(BaseModel):
    """The body of every 422 and 404 answer."""

    detail: ErrorDetail


class Health(BaseModel):
    """``GET /api/health``."""

    status: Literal["ok"]
    version: str
    kernels_ready: bool = Field(description="True once a simulation has run in this process "
                                            "(the compiled kernels are loaded).")


class ScenarioInfo(BaseModel):
    """One built-in scenario."""

    name: str
    model: str
    description: str


class ScenarioList(BaseModel):
    """``GET /api/scenarios``: the built-ins and the choices of the scenario form."""

    scenarios: list[ScenarioInfo]
    models: dict[str, list[str]] = Field(description="Model name -> joints, proximal to distal.")
    segment_tables: list[str]
    integrators: list[str]
    limits: dict[str, int] = Field(description="max_steps, max_saved_samples, default and "
                                               "largest max_samples of /api/simulate.")


class ScenarioDetail(BaseModel):
    """``GET /api/scenarios/{name}``."""

    name: str
    model: str
    description: str
    scenario: dict[str, Any] = Field(description="The scenario as its TOML file gives it.")
    form: dict[str, Any] = Field(description="The same with each passive preset's values "
                                             "written out (explicit keys override a preset).")
    toml: str = Field(description="The TOML file, with its explanatory comments.")


class Samples(BaseModel):
    """How the series were downsampled."""

    sent: int = Field(description="Samples per series in this response.")
    saved: int = Field(description="Samples the run saved (the CSV has them all).")
    stride: int = Field(description="Every stride-th saved sample is sent (and the last).")
    max_samples: int


class SimulateResponse(BaseModel):
    """``POST /api/simulate``."""

    status: Literal["completed", "settled", "diverged", "singular"]
    ok: bool = Field(description="True for completed and settled runs.")
    message: str
    model: str
    joints: list[str]
    encoding: Encoding
    samples: Samples
    columns: dict[str, str | list[float | None]] = Field(
        description="Column name (unit in the name, as in trajectory.csv) -> series.")
    geometry: dict[str, Any] = Field(
        description="form 'chain': segments (name, length_m, com_m, com_offset_m, mass_kg), "
                    "base_rad, sigma, segment_angles_rad (one series per segment), mass_matrix "
                    "{A, B}; for the leg and the seated knee foot (the foot's outline) and, for "
                    "the knee, thigh_length_m; form 'spherical': segments and mass_matrix {D, J}.")
    summary: dict[str, Any] = Field(description="The content of summary.json (scenario echo, "
                                                "solver, final state, energy, pendulum metrics).")
    timing_ms: dict[str, float] = Field(description="Server time, ms: validate, queue (the wait "
                                                    "for a turn to compute), simulate, analyse, "
                                                    "pack and their total.")


# --------------------------------------------------------------------------------------------
# The work behind the endpoints (plain functions, usable without HTTP)
# --------------------------------------------------------------------------------------------
def error_detail(exc: InputError) -> dict[str, Any]:
    """The JSON ``detail`` of an error answer for ``exc``."""
    return {"field": exc.field, "value": _plain(exc.value), "allowed": exc.allowed,
            "hint": exc.hint, "message": str(exc)}


def _plain(value: Any) -> Any:
    """``value`` if it is plain, finite JSON; otherwise its repr (at most 200 characters)."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


def check_budget(sc: Scenario) -> None:
    """Refuse a run longer than :data:`MAX_STEPS` steps or :data:`MAX_SAVED_SAMPLES` samples.

    Raises
    ------
    InputError
        On ``simulation.dt_s`` (too many steps) or ``simulation.save_every`` (too many samples).
    """
    sim = sc.simulation
    steps = sim.n_steps
    if steps > MAX_STEPS:
        raise InputError(
            "simulation.dt_s", sim.dt_s,
            f"at most {MAX_STEPS:,} steps per request in the browser app (dt_s >= "
            f"{sim.duration_s / MAX_STEPS:.3g} s for duration_s = {sim.duration_s:g} s)",
            f"{sim.duration_s:g} s / {sim.dt_s:g} s is {steps:,} steps; raise dt_s, shorten "
            "duration_s, or use 'limbsim run', which has no budget")
    saved = steps // sim.save_every + 1
    if saved > MAX_SAVED_SAMPLES:
        need = math.ceil(steps / (MAX_SAVED_SAMPLES - 1))
        raise InputError(
            "simulation.save_every", sim.save_every,
            f"at most {MAX_SAVED_SAMPLES:,} saved samples per request (save_every >= {need} "
            f"for {steps:,} steps)",
            f"this run would keep {saved:,} samples")


def parse_body(data: Any) -> Any:
    """The request body as parsed JSON (a body sent without a JSON content type arrives raw)."""
    if isinstance(data, bytes | str):
        try:
            return json.loads(data)
        except (ValueError, UnicodeDecodeError) as exc:
            raise InputError("body", None, "a JSON object: a scenario", f"not JSON: {exc}") from None
    return data


def scenario_of(data: Any) -> Scenario:
    """A scenario from the body of a request (validated, budgets not checked)."""
    from limbsim.model.scenario import scenario_from_dict

    return scenario_from_dict(parse_body(data))


def validate(data: Any) -> Scenario:
    """A scenario from the body of a request, checked against the budgets."""
    sc = scenario_of(data)
    check_budget(sc)
    return sc


def downsample_indices(n: int, max_samples: int) -> np.ndarray:
    """Indices of at most ``max_samples`` of ``n`` samples: every stride-th, and the last.

    ``stride = ceil((n - 1) / (max_samples - 1))``; the first and the last sample are always
    included, so the sent series span the whole run.
    """
    if max_samples < 2:
        raise ValueError("max_samples must be at least 2")
    if n <= max_samples:
        return np.arange(n)
    stride = -(-(n - 1) // (max_samples - 1))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def encode_series(values: np.ndarray, encoding: Encoding) -> str | list[float | None]:
    """One series as a base64 string of little-endian float64, or a list (NaN, inf -> None)."""
    arr = np.ascontiguousarray(values, dtype="<f8")
    if encoding == "base64":
        return base64.b64encode(arr.tobytes()).decode("ascii")
    out: list[float | None] = arr.tolist()
    if not np.all(np.isfinite(arr)):
        out = [v if math.isfinite(v) else None for v in arr.tolist()]
    return out


def decode_series(series: str | list[float | None]) -> np.ndarray:
    """The inverse of :func:`encode_series` (None -> NaN)."""
    if isinstance(series, str):
        return np.frombuffer(base64.b64decode(series), dtype="<f8").copy()
    return np.array([np.nan if v is None else v for v in series], dtype=float)


def build_model_of(sc: Scenario) -> Chain | SphericalKnee:
    """The model (chain or two-angle knee) that :func:`limbsim.sim.simulation.run` builds for ``sc``."""
    from limbsim.model.chain import build_model

    return build_model(sc.model, sc.to_subject(), sc.subject.segments, sc.environment.gravity_m_s2)


def segment_angles(chain: Chain, q_deg: np.ndarray) -> np.ndarray:
    """Segment angles theta (samples, n), rad, from joint angles ``q_deg`` (samples, n), deg.

    theta_i = theta_{i-1} + sigma_i q_i, theta_0 = base (sigma_i = +-1): the inverse of
    q_i = sigma_i (theta_i - theta_{i-1}), as :meth:`limbsim.model.chain.Chain.segment_angles`.
    """
    q = np.radians(np.atleast_2d(q_deg))
    theta: np.ndarray = chain.base_rad + np.cumsum(np.asarray(chain.sigma) * q, axis=1)
    return theta


def geometry(sc: Scenario, result: Result, idx: np.ndarray, encoding: Encoding) -> dict[str, Any]:
    """What the page needs to draw the limb and M(q) at the sent samples ``idx``."""
    from limbsim.model.chain import Chain

    model = build_model_of(sc)
    segs = (model.segment,) if not isinstance(model, Chain) else model.segments
    seg_rows = [{"name": s.name, "length_m": s.length_m, "com_m": s.com_m,
                 "com_offset_m": s.com_offset_m, "mass_kg": s.mass_kg} for s in segs]
    if not isinstance(model, Chain):
        return {"form": "spherical", "segments": seg_rows,
                "mass_matrix": {"D": model.D, "J": model.J,
                                "formula": "M(q) = [[D, 0], [0, J sin^2 theta]]"}}
    q_deg = np.column_stack([result[f"{j}_deg"][idx] for j in model.joints])
    theta = segment_angles(model, q_deg)
    out: dict[str, Any] = {
        "form": "chain",
        "segments": seg_rows,
        "base_rad": model.base_rad,
        "sigma": [float(s) for s in model.sigma],
        "segment_angles_rad": [encode_series(theta[:, i], encoding) for i in range(model.n)],
        "mass_matrix": {"A": model.A.tolist(), "B": model.B.tolist(),
                        "formula": "M_ii = A_ii; M_ij = M_ji = A_ij cos(theta_i - theta_j) + "
                                   "B_ij sin(theta_i - theta_j) (i < j), theta = "
                                   "segment_angles_rad"},
    }
    if model.kind in ("knee", "leg"):
        out.update(_leg_drawing(sc, model))
    return out


def _leg_drawing(sc: Scenario, chain: Chain) -> dict[str, Any]:
    """How to draw the foot (and, for the seated knee, the fixed thigh's length).

    A foot segment's axis continues the shank (limbsim.model.anthropometry), so it is drawn as the
    triangle ankle - heel - toe instead: ``foot`` gives the segment index, the ankle's distance
    along that segment's axis from its proximal joint (0 for the leg's foot, the shank length for
    the knee's shank+foot), and heel and toe as (along, across) from the ankle, m, ``across``
    anterior positive when the limb hangs. The sole is FOOT_ANKLE_HEIGHT x BH below the ankle,
    the heel FOOT_ANKLE_FROM_HEEL of the foot length behind it.
    """
    from limbsim.model.anthropometry import FOOT_ANKLE_FROM_HEEL, FOOT_ANKLE_HEIGHT, segments

    thigh, _, foot = segments(sc.subject.segments, "leg", sc.to_subject())
    sole = FOOT_ANKLE_HEIGHT * sc.subject.height_m
    index = chain.n - 1
    out: dict[str, Any] = {"foot": {
        "segment": index,
        "ankle_along_m": 0.0 if chain.kind == "leg" else chain.segments[index].length_m,
        "heel": [sole, -FOOT_ANKLE_FROM_HEEL * foot.length_m],
        "toe": [sole, (1.0 - FOOT_ANKLE_FROM_HEEL) * foot.length_m]}}
    if chain.kind == "knee":
        out["thigh_length_m"] = thigh.length_m
    return out


def simulate_payload(data: Any, max_samples: int = DEFAULT_MAX_SAMPLES,
                     encoding: Encoding = "base64") -> dict[str, Any]:
    """Validate ``data``, run it, and build the ``/api/simulate`` answer (a JSON-able dict).

    Raises
    ------
    InputError
        An invalid scenario or one over the budgets.
    """
    from limbsim.io.outputs import analyse
    from limbsim.sim.simulation import run

    t0 = time.perf_counter()
    sc = validate(data)
    t1 = time.perf_counter()
    result = run(sc, raise_on_divergence=False)
    t2 = time.perf_counter()
    analyse(result)
    t3 = time.perf_counter()
    n = int(result.t.shape[0])
    idx = downsample_indices(n, max_samples)
    columns = {name: encode_series(values[idx], encoding) for name, values in result.columns.items()}
    payload: dict[str, Any] = {
        "status": result.status,
        "ok": result.ok,
        "message": result.message,
        "model": sc.model,
        "joints": list(result.joints),
        "encoding": encoding,
        "samples": {"sent": int(idx.shape[0]), "saved": n,
                    "stride": int(idx[1] - idx[0]) if idx.shape[0] > 1 else 1,
                    "max_samples": max_samples},
        "columns": columns,
        "geometry": geometry(sc, result, idx, encoding),
        "summary": result.summary(),
    }
    t4 = time.perf_counter()
    payload["timing_ms"] = {"validate": 1e3 * (t1 - t0), "simulate": 1e3 * (t2 - t1),
                            "analyse": 1e3 * (t3 - t2), "pack": 1e3 * (t4 - t3),
                            "total": 1e3 * (t4 - t0)}
    _KERNELS_READY.set()
    return payload


def model_payload(data: Any) -> dict[str, Any]:
    """The ``/api/model`` answer: :func:`limbsim.analysis.matrix_form.to_dict` plus text and LaTeX."""
    from limbsim.analysis import matrix_form
    from limbsim.model.chain import Chain

    model = build_model_of(scenario_of(data))
    out = matrix_form.to_dict(model)
    if isinstance(model, Chain):
        out["mass_matrix"] = {"A": model.A.tolist(), "B": model.B.tolist()}
    out["text"] = matrix_form.render_text(model)
    out["latex"] = matrix_form.render_latex(model)
    return out


def csv_text(data: Any) -> str:
    """The full-resolution trajectory CSV of the scenario ``data`` (as ``limbsim run`` writes it)."""
    from limbsim.sim.simulation import run

    result = run(validate(data), raise_on_divergence=False)
    with tempfile.TemporaryDirectory(prefix="limbsim-csv-") as folder:
        path = result.write_csv(Path(folder) / "trajectory.csv")
        return path.read_text(encoding="utf-8")


def form_dict(sc: Scenario) -> dict[str, Any]:
    """``scenario_to_dict(sc)`` with each passive table's resolved values written out.

    The preset name stays (explicit keys override a preset), so the result is a valid scenario
    that runs exactly as ``sc`` and that a form can show value by value.
    """
    from limbsim.model.scenario import scenario_to_dict

    out = scenario_to_dict(sc)
    for joint, table in out.get("joints", {}).items():
        passive = sc.joints[joint].passive
        if passive is not None:
            table["passive"] = {**table["passive"], **dataclasses.asdict(passive.resolve(joint))}
    return out


@lru_cache(maxsize=1)
def scenario_index() -> tuple[dict[str, str], ...]:
    """The built-in scenarios as (name, model, description) dicts, sorted by name."""
    from limbsim.model.scenario import builtin_scenarios, builtin_toml

    rows = []
    for name, description in builtin_scenarios().items():
        model = str(tomllib.loads(builtin_toml(name)).get("model", ""))
        rows.append({"name": name, "model": model, "description": description})
    return tuple(rows)


def warm_up() -> None:
    """Load (or compile, on a machine's first run) the kernels of every model: a tiny run each."""
    from limbsim.model.scenario import scenario_from_dict
    from limbsim.sim.simulation import run

    sim = {"duration_s": 0.01, "dt_s": 0.001}
    subject = {"mass_kg": 70.0, "height_m": 1.72}
    passive = {"c": 1.0, "k1": 1.0, "k2": 1.0, "k3": 1.0, "k4": 1.0, "phi1_deg": -10.0,
               "phi2_deg": 100.0}
    pd = {"kp": 1.0, "kd": 0.1, "torque_limit_n_m": 10.0}
    scenarios = [
        {"model": "knee", "subject": subject, "simulation": sim, "muscle": {},
         "stimulation": {"profile": "step"}, "joints": {"knee": {"passive": passive}}},
        {"model": "arm", "subject": subject, "simulation": sim,
         "joints": {"elbow": {"passive": passive, "active": pd}}},
        {"model": "leg", "subject": subject, "simulation": sim},
        {"model": "knee-spherical", "subject": subject, "simulation": sim},
    ]
    for data in scenarios:
        run(scenario_from_dict(data), raise_on_divergence=False)
    import limbsim.analysis.pendulum  # noqa: F401  (the pendulum metrics of passive knee runs; scipy)

    _KERNELS_READY.set()


_KERNELS_READY = threading.Event()


# --------------------------------------------------------------------------------------------
# The application
# --------------------------------------------------------------------------------------------
_ERRORS: dict[int | str, dict[str, Any]] = {422: {"model": ErrorResponse,
                                                  "description": "Invalid input or over budget"}}


#: The allowed values of the query parameters, in words (for error answers).
_QUERY_ALLOWED = {"query.max_samples": f"an integer from 2 to {MAX_SAMPLES_LIMIT}",
                  "query.encoding": "base64 or json"}


def _error_response(exc: InputError, status: int = 422) -> JSONResponse:
    return JSONResponse(status_code=status, content={"detail": error_detail(exc)})


def _request_error(request: Request, exc: Exception) -> JSONResponse:
    """A malformed request (not JSON, a bad query parameter) in the shape of every other error."""
    errors = exc.errors() if isinstance(exc, RequestValidationError) else []
    first: Mapping[str, Any] = errors[0] if errors else {}
    loc = [str(p) for p in first.get("loc", ("body",))]
    field = loc[0] if loc[0] == "body" else ".".join(loc)
    message = str(first.get("msg", "invalid request"))
    allowed = _QUERY_ALLOWED.get(field, "a JSON object: a scenario" if field == "body" else message)
    value = first.get("input")
    if field == "body" and isinstance(value, str | bytes):
        value = None  # the raw body is not worth echoing
    return _error_response(InputError(field, _plain(value), allowed, message))


def _input_error(request: Request, exc: Exception) -> JSONResponse:
    if isinstance(exc, InputError):
        return _error_response(exc)
    return _error_response(InputError("scenario", None, "a scenario that can be simulated",
                                      str(exc)))


def _attachment(text: str, media_type: str, filename: str) -> Response:
    return Response(content=text, media_type=media_type,
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})


def _plotly_js() -> Path:
    """plotly.min.js of the installed ``plotly`` package."""
    path = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))
    if not path.is_file():  # pragma: no cover - a broken plotly installation
        raise FileNotFoundError(f"plotly.min.js not found at {path}")
    return path


def _install_openapi(app: FastAPI, scenario_bodies: tuple[str, ...]) -> None:
    """Make the schema show the scenario schema as the request body of ``scenario_bodies``."""
    from limbsim.model.scenario import Scenario

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        schema = get_openapi(title=app.title, version=app.version, description=app.description,
                             routes=app.routes)
        sc_schema = Scenario.model_json_schema(ref_template="#/components/schemas/{model}")
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        components.update(sc_schema.pop("$defs", {}))
        components["Scenario"] = sc_schema
        example = {"model": "knee", "subject": {"mass_kg": 70.0, "height_m": 1.72},
                   "initial": {"knee_deg": 0.0},
                   "joints": {"knee": {"passive": {"preset": "davy-audu-1987", "c": 0.4}}},
                   "simulation": {"duration_s": 10.0, "dt_s": 0.001}}
        for path in scenario_bodies:
            schema["paths"][path]["post"]["requestBody"] = {
                "required": True,
                "content": {"application/json": {
                    "schema": {"$ref": "#/components/schemas/Scenario"}, "example": example}}}
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]


def create_app() -> FastAPI:
    """The FastAPI application: the JSON API under ``/api``, the page at ``/``."""
    from limbsim.model import anthropometry
    from limbsim.model.scenario import INTEGRATORS, MODEL_JOINTS, builtin_toml, load_scenario

    app = FastAPI(title="limbsim", version=__version__,
                  description="Subject-specific limb models: edit a scenario, simulate it, "
                              "look at the result. See limbsim.app.server for the contract.")
    app.add_exception_handler(RequestValidationError, _request_error)
    app.add_exception_handler(LimbsimError, _input_error)

    @app.get("/api/health", response_model=Health, tags=["api"])
    def health() -> Health:
        """The server is up."""
        return Health(status="ok", version=__version__, kernels_ready=_KERNELS_READY.is_set())

    @app.get("/api/scenarios", response_model=ScenarioList, tags=["api"])
    def scenarios() -> ScenarioList:
        """The built-in scenarios and the choices of the scenario form."""
        return ScenarioList(
            scenarios=[ScenarioInfo(**row) for row in scenario_index()],
            models={k: list(v) for k, v in MODEL_JOINTS.items()},
            segment_tables=list(anthropometry.TABLES),
            integrators=list(INTEGRATORS),
            limits={"max_steps": MAX_STEPS, "max_saved_samples": MAX_SAVED_SAMPLES,
                    "default_max_samples": DEFAULT_MAX_SAMPLES, "max_samples": MAX_SAMPLES_LIMIT})

    @app.get("/api/scenarios/{name}", response_model=ScenarioDetail, tags=["api"],
             responses={404: {"model": ErrorResponse, "description": "No such built-in"}})
    def scenario(name: str) -> ScenarioDetail | JSONResponse:
        """One built-in scenario: as written, with its presets' values, and its TOML."""
        from limbsim.model.scenario import scenario_to_dict

        try:
            toml = builtin_toml(name)
        except InputError as exc:
            return _error_response(exc, status=404)
        sc = load_scenario(name)
        return ScenarioDetail(name=name, model=sc.model, description=sc.description,
                              scenario=scenario_to_dict(sc), form=form_dict(sc), toml=toml)

    @app.post("/api/simulate", response_model=None, tags=["api"],
              responses={200: {"model": SimulateResponse, "description": "The run"}, **_ERRORS})
    def simulate(
        body: ScenarioBody,
        max_samples: Annotated[int, Query(ge=2, le=MAX_SAMPLES_LIMIT, description=(
            "Largest number of samples per series."))] = DEFAULT_MAX_SAMPLES,
        encoding: Annotated[Encoding, Query(description=(
            "base64 (little-endian float64) or json (number lists)."))] = "base64",
    ) -> Response:
        """Run a scenario; the series are downsampled to ``max_samples`` (the CSV has all)."""
        arrived = time.perf_counter()
        with _RUNS:
            queue = 1e3 * (time.perf_counter() - arrived)
            payload = simulate_payload(body, max_samples, encoding)
            payload["timing_ms"]["queue"] = queue
            start = time.perf_counter()
            content = json.dumps(payload, separators=(",", ":"), allow_nan=False)
            serialize = 1e3 * (time.perf_counter() - start)
        timing = payload["timing_ms"]
        header = ", ".join(f"{k};dur={v:.2f}" for k, v in
                           (*timing.items(), ("serialize", serialize)))
        return Response(content=content, media_type="application/json",
                        headers={"Server-Timing": header})

    @app.post("/api/model", tags=["api"], responses=_ERRORS)
    def model(body: ScenarioBody) -> dict[str, Any]:
        """Segments, named constants and matrix form of the scenario's model."""
        with _RUNS:
            return model_payload(body)

    @app.post("/api/csv", tags=["api"], response_class=Response, responses={
        200: {"content": {"text/csv": {}}, "description": "trajectory.csv"}, **_ERRORS})
    def csv(body: ScenarioBody) -> Response:
        """The run's full-resolution trajectory CSV (as ``limbsim run`` writes it)."""
        with _RUNS:
            text = csv_text(body)
        return _attachment(text, "text/csv", "trajectory.csv")

    @app.post("/api/toml", tags=["api"], response_class=Response, responses={
        200: {"content": {"application/toml": {}}, "description": "scenario.toml"}, **_ERRORS})
    def toml(body: ScenarioBody) -> Response:
        """The scenario as a TOML file, after validation (``limbsim run FILE`` reads it)."""
        from limbsim.model.scenario import scenario_to_toml

        return _attachment(scenario_to_toml(scenario_of(body)), "application/toml",
                           "scenario.toml")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(_WEB / "index.html", headers={"Cache-Control": "no-cache"})

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(_plotly_js(), media_type="text/javascript",
                            headers={"Cache-Control": "public, max-age=86400"})

    app.mount("/static", StaticFiles(directory=_WEB), name="static")
    _install_openapi(app, ("/api/simulate", "/api/model", "/api/csv", "/api/toml"))
    return app


# --------------------------------------------------------------------------------------------
# Serving
# --------------------------------------------------------------------------------------------
def check_port(host: str, port: int) -> None:
    """Fail early, in one line, if ``host:port`` cannot be bound.

    Raises
    ------
    InputError
        On ``--port`` (out of range or in use) or ``--host`` (not an address of this machine).
    """
    if not 1 <= port <= 65535:
        raise InputError("--port", port, "1 to 65535")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise InputError("--host", host, "an address of this machine, e.g. 127.0.0.1",
                         str(exc)) from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRNOTAVAIL:
                raise InputError("--host", host, "an address of this machine, e.g. 127.0.0.1",
                                 exc.strerror) from None
            other = port + 1 if port < 65535 else 8050
            raise InputError("--port", port, "a free TCP port",
                             f"{host}:{port}: {exc.strerror}; try --port {other}") from None


def _is_loopback(host: str) -> bool:
    return host in ("localhost", "::1") or host.startswith("127.")


def serve(host: str = "127.0.0.1", port: int = 8050, open_browser: bool = False,
          on_started: Callable[[str], None] | None = None) -> None:
    """Serve the app with uvicorn until interrupted (Ctrl+C).

    Parameters
    ----------
    host, port
        Where to listen; the loopback interface by default. The app has no authentication, so a
        non-loopback host is served with a warning.
    open_browser
        Open the page in the default web browser once the server is listening.
    on_started
        Called with the page's URL once the server is listening (after the browser is opened).

    Raises
    ------
    InputError
        The port is out of range or in use, or the host is not an address of this machine.
    """
    import uvicorn

    check_port(host, port)
    if not _is_loopback(host):
        print(f"limbsim gui: warning: listening on {host}: the app has no authentication; "
              "anyone who can reach this address can run simulations", file=sys.stderr)
    app = create_app()
    server = uvicorn.Server(uvicorn.Config(app, host=host, port=port, log_level="info"))
    shown = "127.0.0.1" if host in ("0.0.0.0", "") else (f"[{host}]" if ":" in host else host)
    url = f"http://{shown}:{port}/"
    threading.Thread(target=warm_up, name="limbsim-warm-up", daemon=True).start()

    def when_started() -> None:
        while not server.started and not server.should_exit:
            time.sleep(0.05)
        if not server.started:
            return
        print(f"limbsim gui: open {url} (Ctrl+C to stop)", file=sys.stderr)
        if open_browser:
            webbrowser.open(url)
        if on_started is not None:
            on_started(url)

    threading.Thread(target=when_started, name="limbsim-started", daemon=True).start()
    server.run()
