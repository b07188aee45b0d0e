"""The browser app's routes (``limbsim gui``): the FastAPI JSON API and the page that drives it.

Start it with ``limbsim gui [--host 127.0.0.1] [--port 8050] [--open]`` (or
:func:`limbsim.app.server.serve`). The app has no authentication: it binds to the loopback
interface by default. The request and response shapes are in :mod:`limbsim.app.payloads`, the
budgets in :mod:`limbsim.app.budget`, the work behind each endpoint in :mod:`limbsim.app.answers`.

JSON API (the OpenAPI schema is at ``/openapi.json``; ``/docs`` is a reference page rendered
from it on the server, with nothing loaded from the network, where FastAPI's Swagger UI would
load its scripts from a CDN and stay blank offline):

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
``POST /api/optimize``      body: the knee reach-and-hold's target, timing, weights and knots
                            (:class:`~limbsim.app.jobs.OptimiseBody`). Starts the optimisation in
                            the background (202, the job; 409 while another runs)
``GET  /api/optimize/{j}``  the job's progress; once ``done``, the optimised and PID runs'
                            series, the knots and the comparison (:mod:`limbsim.app.jobs`)
``DELETE`` (that path)      cancel it (it ends with the best point so far)
==========================  ======================================================================

Errors. Every invalid input is answered with status 422 (404 for an unknown built-in name) and
``{"detail": {"field", "value", "allowed", "hint", "message"}}``: ``field`` is the dotted
scenario key (``joints.knee.passive.c``, ``subject.height_m``) or ``body`` / ``query.<name>``
for a malformed request. A request whose run would take more than
:data:`~limbsim.app.budget.MAX_STEPS` steps (duration_s / dt_s), or keep more than
:data:`~limbsim.app.budget.MAX_SAVED_SAMPLES` samples (steps / save_every), is refused the same
way, naming ``simulation.dt_s`` or ``simulation.save_every``; ``limbsim run`` has no such budget.

Downsampling. ``/api/simulate`` sends at most ``max_samples`` samples per series (query
parameter, default :data:`~limbsim.app.payloads.DEFAULT_MAX_SAMPLES` = 2000): every
``stride``-th saved sample, ``stride = ceil((saved - 1) / (max_samples - 1))``, with the first
and the last sample always kept. The samples are real states of the run (no averaging), so the
animation, the charts and M(q) all show the same instants; the page interpolates linearly
between them. (A peak narrower than a stride, 6 ms for a 10 s run at dt 1 ms, can look a little
lower than in the CSV.) The full-resolution data is ``POST /api/csv`` (the run is repeated; runs
are deterministic).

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

The page (``limbsim/app/web/``: plain HTML, CSS and ES modules, no build step) is served at ``/``
and ``/static/``; plotly.js comes from the installed ``plotly`` package at
``/vendor/plotly.min.js``; nothing is loaded from the network.

Budgets. A request is answered within the app's time budget
(:data:`~limbsim.app.budget.TIME_BUDGET_S` = 30 s by default, ``limbsim gui --time-budget-s``)
counted from its arrival: an adaptive integration still running when it is spent is answered
422 on ``simulation.integrator``; a request that gets no turn within it is answered 503.
Bodies are JSON only (``Content-Type: application/json``, else 415) and at most
:data:`~limbsim.app.budget.MAX_BODY_BYTES` long (else 413, before the body is read). Error
answers quote at most :data:`~limbsim.errors.QUOTE_CHARS` characters of a value.

Concurrency. The endpoints are ``async``: the event loop keeps accepting and answering
requests (``/api/health`` among them) while runs are computed in worker threads, at most
:data:`~limbsim.app.gate.MAX_CONCURRENT_RUNS` at once (simulation, packing); the others wait for
a turn without holding a thread, so fifty queued requests cost what a few cost. A scenario is
validated before its request waits for a turn: a malformed one is answered at once, however
busy the server is.
A run is cancelled within milliseconds when its client disconnects or the server shuts down
(the first Ctrl+C of ``limbsim gui``); see :mod:`limbsim.app.gate`. ``timing_ms.queue`` is the
wait for a turn; ``/api/health`` counts the requests in progress.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

from fastapi import Body, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from limbsim import __version__
from limbsim.app.answers import (
    KERNELS_READY,
    csv_text,
    form_dict,
    model_payload,
    scenario_index,
    simulate_payload,
)
from limbsim.app.budget import (
    MAX_BODY_BYTES,
    MAX_SAVED_SAMPLES,
    MAX_STEPS,
    TIME_BUDGET_S,
    Turn,
    scenario_of,
    validate,
)
from limbsim.app.gate import Gate, Unavailable
from limbsim.app.jobs import Busy, Jobs, JobStatus, OptimiseBody
from limbsim.app.payloads import (
    DEFAULT_MAX_SAMPLES,
    MAX_SAMPLES_LIMIT,
    Encoding,
    ErrorResponse,
    Health,
    ScenarioDetail,
    ScenarioInfo,
    ScenarioList,
    SimulateResponse,
    error_detail,
    plain_value,
)
from limbsim.errors import Cancelled, InputError, LimbsimError

#: A request body holding a scenario (its schema is put into the OpenAPI document by hand).
ScenarioBody = Annotated[Any, Body()]

_WEB = Path(str(resources.files("limbsim.app") / "web"))


_ERRORS: dict[int | str, dict[str, Any]] = {
    413: {"model": ErrorResponse, "description": "Body too large"},
    415: {"model": ErrorResponse, "description": "Body not sent as JSON"},
    422: {"model": ErrorResponse, "description": "Invalid input or over budget"},
    503: {"model": ErrorResponse, "description": "Busy past the time budget, or shutting down"}}


#: The allowed values of the query parameters, in words (for error answers).
_QUERY_ALLOWED = {"query.max_samples": f"an integer from 2 to {MAX_SAMPLES_LIMIT}",
                  "query.encoding": "base64 or json"}


def _error_response(exc: InputError, status: int = 422) -> JSONResponse:
    return JSONResponse(status_code=status, content={"detail": error_detail(exc)})


async def _request_error(request: Request, exc: Exception) -> JSONResponse:
    """A malformed request (not JSON, a bad query parameter) in the shape of every other error."""
    errors = exc.errors() if isinstance(exc, RequestValidationError) else []
    first: Mapping[str, Any] = errors[0] if errors else {}
    loc = [str(p) for p in first.get("loc", ("body",))]
    field = loc[0] if loc[0] == "body" else ".".join(loc)
    message = str(first.get("msg", "invalid request"))
    allowed = _QUERY_ALLOWED.get(field, "a JSON object: a scenario" if field == "body" else message)
    value = first.get("input")
    if field == "body" and first.get("type") == "missing":
        return _error_response(InputError("body", "<empty>", allowed, "the body is empty"))
    if first.get("type") == "json_invalid":  # say where the JSON breaks and quote its start
        where = f" at character {loc[1]}" if len(loc) > 1 else ""
        reason = first.get("ctx", {}).get("error", message)
        text = (await request.body()).decode("utf-8", errors="replace")
        return _error_response(InputError("body", plain_value(text), allowed,
                                          f"not JSON: {reason}{where}"))
    return _error_response(InputError(field, plain_value(value), allowed, message))


def _input_error(request: Request, exc: Exception) -> JSONResponse:
    if isinstance(exc, InputError):
        return _error_response(exc)
    if isinstance(exc, Cancelled):  # the server is shutting down (or nobody reads the answer)
        closing = request.app.state.gate.closing
        return _unavailable(Unavailable(
            "the server is shutting down" if closing else "the client went away",
            f"the run was {exc}"))
    return _error_response(InputError("scenario", None, "a scenario that can be simulated",
                                      str(exc)))


def _unavailable(exc: Unavailable) -> JSONResponse:
    return JSONResponse(status_code=503, content={"detail": {
        "field": "server", "value": None, "allowed": "a turn within the time budget",
        "hint": exc.hint, "message": str(exc)}})


class BodyRules:
    """ASGI middleware for the POST endpoints: a body is JSON (415 otherwise) of at most
    ``limit`` bytes (413 otherwise, answered before more than ``limit`` bytes are read, whether
    or not the client sent a Content-Length). The checked body is handed on unchanged, and the
    messages after it (the client's disconnect) too, so a run can be cancelled."""

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY_BYTES) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "POST":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        kind = headers.get("content-type", "")
        if kind.split(";")[0].strip().lower() != "application/json":
            await _error_response(InputError(
                "body", f"Content-Type: {kind}" if kind else "no Content-Type",
                "a JSON body sent with Content-Type: application/json",
                "the API reads JSON only"), status=415)(scope, receive, send)
            return
        length = headers.get("content-length", "")
        if length.isdigit() and int(length) > self.limit:
            await self._too_large(f"{int(length):,} bytes", scope, receive, send)
            return
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":  # the client went away while sending
                return
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            more = message.get("more_body", False)
            if size > self.limit:
                await self._too_large(f"more than {self.limit:,} bytes", scope, receive, send)
                return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _too_large(self, value: str, scope: Scope, receive: Receive, send: Send) -> None:
        await _error_response(InputError(
            "body", value, f"a body of at most {self.limit:,} bytes",
            "a scenario is a few kB"), status=413)(scope, receive, send)


def _attachment(text: str, media_type: str, filename: str) -> Response:
    return Response(content=text, media_type=media_type,
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})


def _plotly_js() -> Path:
    """plotly.min.js of the installed ``plotly`` package."""
    path = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))
    if not path.is_file():  # pragma: no cover - a broken plotly installation
        raise FileNotFoundError(f"plotly.min.js not found at {path}")
    return path


def api_page(schema: dict[str, Any]) -> str:
    """The ``/docs`` page: every operation of the OpenAPI ``schema`` (method, path, summary,
    description, parameters, request body and responses, with the schemas they refer to linked
    to their definitions below), as plain HTML."""
    import html

    esc = html.escape

    def ref(obj: Any) -> str:
        if isinstance(obj, dict) and "$ref" in obj:
            name = obj["$ref"].rpartition("/")[2]
            return f"<a href='#schema-{esc(name)}'>{esc(name)}</a>"
        if isinstance(obj, dict) and obj.get("type") == "array":
            return "array of " + ref(obj.get("items", {}))
        if isinstance(obj, dict) and "enum" in obj:
            return " | ".join(f"<code>{esc(str(v))}</code>" for v in obj["enum"])
        if isinstance(obj, dict) and ("anyOf" in obj or "oneOf" in obj):
            return " or ".join(ref(o) for o in (obj.get("anyOf") or obj.get("oneOf") or []))
        return esc(str(obj.get("type", "object"))) if isinstance(obj, dict) else esc(str(obj))

    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{esc(schema['info']['title'])}"
             " API</title><style>body{font-family:sans-serif;max-width:60em;margin:2em auto;"
             "line-height:1.4}code,pre{background:#f4f4f4}th{text-align:left}td,th{padding:2px 8px;"
             "vertical-align:top}h3{margin-bottom:0.2em}</style></head><body>",
             f"<h1>{esc(schema['info']['title'])} {esc(schema['info']['version'])} API</h1>",
             f"<p>{esc(schema['info'].get('description', ''))} The machine-readable schema: "
             "<a href='/openapi.json'>/openapi.json</a>.</p>"]
    for path, operations in schema.get("paths", {}).items():
        for method, op in operations.items():
            parts.append(f"<h3><code>{esc(method.upper())} {esc(path)}</code> "
                         f"{esc(op.get('summary', ''))}</h3>")
            if op.get("description"):
                parts.append(f"<p>{esc(op['description'])}</p>")
            params = op.get("parameters", [])
            if params:
                rows = "".join(f"<tr><td><code>{esc(p['name'])}</code></td><td>{esc(p['in'])}</td>"
                               f"<td>{ref(p.get('schema', {}))}</td>"
                               f"<td>{esc(p.get('description', ''))}</td></tr>" for p in params)
                parts.append(f"<table><tr><th>parameter</th><th>in</th><th>type</th><th></th></tr>"
                             f"{rows}</table>")
            body = op.get("requestBody", {}).get("content", {})
            for media, content in body.items():
                parts.append(f"<p>body ({esc(media)}): {ref(content.get('schema', {}))}</p>")
            answers = ", ".join(
                f"{esc(code)} " + "; ".join(ref(c.get("schema", {})) for c in r.get("content", {}).values())
                for code, r in op.get("responses", {}).items())
            parts.append(f"<p>responses: {answers}</p>")
    parts.append("<h2>Schemas</h2>")
    for name, definition in schema.get("components", {}).get("schemas", {}).items():
        parts.append(f"<h3 id='schema-{esc(name)}'>{esc(name)}</h3>")
        if definition.get("description"):
            parts.append(f"<p>{esc(definition['description'])}</p>")
        props = definition.get("properties", {})
        if props:
            required = set(definition.get("required", []))
            rows = "".join(f"<tr><td><code>{esc(k)}</code>{' (required)' if k in required else ''}"
                           f"</td><td>{ref(v)}</td><td>{esc(str(v.get('description', '')))}</td></tr>"
                           for k, v in props.items())
            parts.append(f"<table>{rows}</table>")
    parts.append("</body></html>")
    return "\n".join(parts)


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


def create_app(time_budget_s: float = TIME_BUDGET_S) -> FastAPI:
    """The FastAPI application: the JSON API under ``/api``, the page at ``/``.

    ``time_budget_s`` is the wall time a request may take from its arrival to its answer (see
    the module's Budgets). ``app.state.gate`` (:class:`~limbsim.app.gate.Gate`) holds the runs:
    ``app.state.gate.close()`` cancels them all (:func:`limbsim.app.server.serve` calls it on
    the first Ctrl+C)."""
    from limbsim.model import anthropometry
    from limbsim.model.scenario import INTEGRATORS, MODEL_JOINTS, builtin_toml, load_scenario

    if not (math.isfinite(time_budget_s) and time_budget_s > 0):
        raise InputError("--time-budget-s", time_budget_s, "a number of seconds above 0")
    app = FastAPI(title="limbsim", version=__version__, docs_url=None, redoc_url=None,
                  description="Subject-specific limb models: edit a scenario, simulate it, "
                              "look at the result. See limbsim.app.api for the contract.")
    app.add_exception_handler(RequestValidationError, _request_error)
    app.add_exception_handler(LimbsimError, _input_error)
    app.add_exception_handler(Unavailable, lambda request, exc: _unavailable(exc))
    app.add_middleware(BodyRules)
    gate = app.state.gate = Gate(time_budget_s)

    @app.get("/docs", include_in_schema=False)
    def docs() -> Response:
        return Response(api_page(app.openapi()), media_type="text/html")

    @app.get("/api/health", response_model=Health, tags=["api"])
    def health() -> Health:
        """The server is up."""
        return Health(status="ok", version=__version__, kernels_ready=KERNELS_READY.is_set(),
                      requests_in_progress=gate.active, requests_waiting=gate.waiting,
                      time_budget_s=gate.time_budget_s)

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
    async def simulate(
        request: Request,
        body: ScenarioBody,
        max_samples: Annotated[int, Query(ge=2, le=MAX_SAMPLES_LIMIT, description=(
            "Largest number of samples per series."))] = DEFAULT_MAX_SAMPLES,
        encoding: Annotated[Encoding, Query(description=(
            "base64 (little-endian float64) or json (number lists)."))] = "base64",
    ) -> Response:
        """Run a scenario; the series are downsampled to ``max_samples`` (the CSV has all)."""

        start = time.perf_counter()
        sc = validate(body)  # before a turn: a malformed scenario never waits for one
        checked = 1e3 * (time.perf_counter() - start)

        def work(turn: Turn) -> tuple[str, dict[str, float]]:
            queue = 1e3 * (turn.budget_s - (turn.deadline - time.perf_counter()))
            payload = simulate_payload(sc, max_samples, encoding, turn)
            payload["timing_ms"].update(validate=checked, queue=queue)
            start = time.perf_counter()
            content = json.dumps(payload, separators=(",", ":"), allow_nan=False)
            return content, {**payload["timing_ms"], "serialize": 1e3 * (time.perf_counter() - start)}

        content, timing = await gate.run(request, work)
        header = ", ".join(f"{k};dur={v:.2f}" for k, v in timing.items())
        return Response(content=content, media_type="application/json",
                        headers={"Server-Timing": header})

    jobs = app.state.jobs = Jobs()

    @app.post("/api/optimize", response_model=JobStatus, status_code=202, tags=["api"],
              responses={409: {"model": ErrorResponse, "description": "One is running"},
                         **_ERRORS},
              openapi_extra={"requestBody": {"required": False, "content": {
                  "application/json": {"schema": OptimiseBody.model_json_schema()}}}})
    def optimize_start(body: Annotated[dict[str, Any], Body(
            description="OptimiseBody: angle_deg, reach_s, hold_s, tracking, effort, fatigue, "
                        "knots (each optional)")]) -> JobStatus | JSONResponse:
        """Start optimising the knee's reach and hold (see limbsim.app.jobs); poll
        ``GET /api/optimize/{job}``."""
        checked = OptimiseBody.checked(body)  # an InputError naming the key: 422
        try:
            return jobs.status(jobs.start(checked))
        except Busy as exc:
            return _error_response(InputError("job", exc.job, "one optimisation at a time",
                                              str(exc)), status=409)

    @app.get("/api/optimize/{job_id}", response_model=JobStatus, tags=["api"],
             responses={404: {"model": ErrorResponse, "description": "No such job"}})
    def optimize_status(job_id: str) -> JobStatus | JSONResponse:
        """A job's progress, and its result once done."""
        try:
            return jobs.status(jobs.get(job_id))
        except InputError as exc:
            return _error_response(exc, status=404)

    @app.delete("/api/optimize/{job_id}", response_model=JobStatus, tags=["api"],
                responses={404: {"model": ErrorResponse, "description": "No such job"}})
    def optimize_cancel(job_id: str) -> JobStatus | JSONResponse:
        """Cancel a job: it ends after its current iteration, with the best point so far."""
        try:
            job = jobs.get(job_id)
        except InputError as exc:
            return _error_response(exc, status=404)
        job.cancel.set()
        return jobs.status(job)

    @app.post("/api/model", tags=["api"], responses=_ERRORS)
    async def model(request: Request, body: ScenarioBody) -> dict[str, Any]:
        """Segments, named constants and matrix form of the scenario's model."""
        result: dict[str, Any] = await gate.run(request, lambda turn: model_payload(body))
        return result

    @app.post("/api/csv", tags=["api"], response_class=Response, responses={
        200: {"content": {"text/csv": {}}, "description": "trajectory.csv"}, **_ERRORS})
    async def csv(request: Request, body: ScenarioBody) -> Response:
        """The run's full-resolution trajectory CSV (as ``limbsim run`` writes it)."""
        sc = validate(body)  # before a turn, as /api/simulate
        text = await gate.run(request, lambda turn: csv_text(sc, turn))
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
