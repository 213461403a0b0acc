"""meshcat's server, listening on the loopback interface only.

meshcat's own ``meshcat.servers.zmqserver`` binds its ZeroMQ port on 127.0.0.1 but its web port
on every interface (tornado's ``listen(port)``), so anyone on the network could watch or drive
the scene. :func:`start` runs the same bridge in a subprocess with both ports on 127.0.0.1 and
returns a handle whose :meth:`LoopbackServer.close` kills it (no process or port left behind).
Run as ``python -m ftnn.viz.server`` it is that subprocess.
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
import warnings
from dataclasses import dataclass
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

    def close(self) -> None:
        """Kill the server and reap it (idempotent)."""
        if self.process.poll() is None:
            self.process.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(timeout=10)
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()

    def __enter__(self) -> LoopbackServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start() -> LoopbackServer:
    """Start meshcat's server on 127.0.0.1 (both ports) and wait for its URLs.

    Raises:
        ViewerUnavailableError: the subprocess exited (or printed nothing) before serving.

    """
    proc = subprocess.Popen([sys.executable, "-u", "-m", "ftnn.viz.server"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    server = LoopbackServer(zmq_url="", web_url="", process=proc)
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


def _serve() -> None:  # pragma: no cover - runs in the subprocess (covered by the viewer tests)
    """The subprocess: meshcat's ZMQ/websocket bridge with its web port bound to :data:`HOST`."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class Bridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=HOST, **kw)
            return app

    bridge = Bridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":  # pragma: no cover
    _serve()
