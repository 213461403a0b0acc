"""meshcat's server, listening on the loopback interface only.

meshcat's own ``meshcat.servers.zmqserver`` binds its ZeroMQ port on 127.0.0.1 but its web port
on every interface (tornado's ``listen(port)``), so anyone on the network could watch or drive
the scene. :func:`start` runs the same bridge in a subprocess with both ports on 127.0.0.1 and
returns a handle whose :meth:`LoopbackServer.close` kills it (no process or port left behind).
Run as ``python -m ftnn.viz.server [PAGE.html]`` it is that subprocess; with a page, the viewer's
address (``/static/``) serves that page (meshcat's own, with a caption) instead of meshcat's.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ViewerUnavailableError
from ..validation import strict_keywords

#: The only interface the viewer's server listens on.
HOST = "127.0.0.1"


@strict_keywords
@dataclass
class LoopbackServer:
    """A running meshcat server subprocess: its ZeroMQ URL (for ``meshcat.Visualizer``), its web
    URL (for a browser), and the process.
    """

    zmq_url: str
    web_url: str
    process: subprocess.Popen[bytes]
    page: Path | None = None

    def close(self) -> None:
        """Kill the server and reap it, remove its page file (idempotent)."""
        if self.process.poll() is None:
            self.process.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(timeout=10)
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()
        if self.page is not None:
            with contextlib.suppress(OSError):
                self.page.unlink()

    def __enter__(self) -> LoopbackServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start(page: str | None = None) -> LoopbackServer:
    """Start meshcat's server on 127.0.0.1 (both ports) and wait for its URLs.

    Args:
        page: HTML served as the viewer's page (``/static/``) instead of meshcat's ``index.html``
            (which must load ``main.min.js`` and connect, as meshcat's does); None: meshcat's.

    Raises:
        ViewerUnavailableError: the subprocess exited (or printed nothing) before serving.

    """
    path = None
    if page is not None:
        fd, name = tempfile.mkstemp(prefix="ftnn-viewer-", suffix=".html")
        with os.fdopen(fd, "wb") as f:
            f.write(page.encode("utf-8"))
        path = Path(name)
    proc = subprocess.Popen([sys.executable, "-u", "-m", "ftnn.viz.server",
                             *([str(path)] if path else [])],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    server = LoopbackServer(zmq_url="", web_url="", process=proc, page=path)
    try:
        urls: dict[str, str] = {}
        assert proc.stdout is not None
        while len(urls) < 2:
            line = proc.stdout.readline().decode("utf-8", "replace").strip()
            if not line and proc.poll() is not None:
                err = proc.stderr.read().decode("utf-8", "replace") if proc.stderr else ""
                raise ViewerUnavailableError(
                    f"the meshcat server exited with code {proc.returncode} before serving: "
                    f"{err.strip().splitlines()[-1] if err.strip() else 'no message'}")
            key, sep, value = line.partition("=")
            if sep and key in ("zmq_url", "web_url"):
                urls[key] = value
        server.zmq_url, server.web_url = urls["zmq_url"], urls["web_url"]
    except BaseException:
        server.close()
        raise
    return server


def _serve(page: str | None = None) -> None:  # pragma: no cover - the subprocess (viewer tests)
    """The subprocess: meshcat's ZMQ/websocket bridge with its web port bound to :data:`HOST`,
    serving ``page`` (a file) as the viewer's page if given.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import tornado.web
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class Page(tornado.web.RequestHandler):  # type: ignore[misc]
        def get(self) -> None:
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            self.write(Path(str(page)).read_bytes())

    class Bridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def make_app(self) -> Any:
            app = super().make_app()
            if page is not None:  # before meshcat's static handler: the first match serves
                app.wildcard_router.rules.insert(
                    0, tornado.web.url(r"/static/(?:index\.html)?", Page))
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=HOST, **kw)
            return app

    bridge = Bridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # nobody reads our pipes once the URLs are out: meshcat prints a line per websocket and
    # tornado one per request, which would fill them and block the server, so they go nowhere
    sys.stderr.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":  # pragma: no cover
    _serve(sys.argv[1] if len(sys.argv) > 1 else None)
