"""Serving the browser app (``limbsim gui``): check the port, start uvicorn, warm the compiled
kernels up in the background, and open the page in the web browser once the server listens.

The routes are in :mod:`limbsim.app.api`.
"""

from __future__ import annotations

import errno
import socket
import sys
import threading
import time
import webbrowser
from collections.abc import Callable
from types import FrameType

from limbsim._extras import require
from limbsim.app.answers import KERNELS_READY
from limbsim.app.api import create_app
from limbsim.app.budget import TIME_BUDGET_S
from limbsim.errors import InputError

#: Longest wait at shutdown for a response already being computed (a fixed-step run, which is
#: not interrupted, takes about a second at most), s.
_GRACE_S = 5


def warm_up() -> None:
    """Load (or compile, on a machine's first run) the kernels of the built-in scenarios, the
    ones the page offers: a few steps each (:func:`limbsim.sim.warmup.warm_one`), so that after
    ``make setup`` (``limbsim warmup``) this only loads them from the cache."""
    from limbsim.model.scenario import builtin_scenarios
    from limbsim.sim.warmup import warm

    warm(list(builtin_scenarios()), jobs=1)  # in this process: its threads' runs use them
    import limbsim.analysis.pendulum  # noqa: F401  (the pendulum metrics of passive knee runs; scipy)

    KERNELS_READY.set()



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
          on_started: Callable[[str], None] | None = None,
          time_budget_s: float = TIME_BUDGET_S) -> None:
    """Serve the app with uvicorn until interrupted (Ctrl+C).

    The first Ctrl+C (or SIGTERM) stops the server at once: the runs in progress are cancelled
    and answered 503, the connections close, and ``serve`` returns (after SIGTERM the process
    ends with that signal, as uvicorn does).

    Parameters
    ----------
    host, port
        Where to listen; the loopback interface by default. The app has no authentication, so a
        non-loopback host is served with a warning.
    open_browser
        Open the page in the default web browser once the server is listening.
    on_started
        Called with the page's URL once the server is listening (after the browser is opened).
    time_budget_s
        Wall time a request may take from its arrival to its answer, s
        (:data:`~limbsim.app.budget.TIME_BUDGET_S` by default).

    Raises
    ------
    InputError
        The port is out of range or in use, or the host is not an address of this machine.
    """
    require("uvicorn", "limbsim gui (serving the app)")
    require("plotly", "limbsim gui (the page's charts)")
    import uvicorn

    check_port(host, port)
    if not _is_loopback(host):
        print(f"limbsim gui: warning: listening on {host}: the app has no authentication; "
              "anyone who can reach this address can run simulations", file=sys.stderr)
    app = create_app(time_budget_s)
    gate, jobs = app.state.gate, app.state.jobs

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: FrameType | None) -> None:
            gate.close()  # cancel the runs, so that the connections close at once
            jobs.close()  # and the optimisations
            super().handle_exit(sig, frame)

    server = Server(uvicorn.Config(app, host=host, port=port, log_level="info",
                                   timeout_graceful_shutdown=_GRACE_S))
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
    try:
        server.run()
    except KeyboardInterrupt:  # uvicorn raises the Ctrl+C it caught again once it has stopped
        pass
    print("limbsim gui: stopped", file=sys.stderr)
