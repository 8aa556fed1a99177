"""The live meshcat server, listening on one address only (loopback by default).

meshcat 0.3.2's own server listens on every interface although it prints 127.0.0.1.
`MeshcatServer` runs meshcat's zmq/websocket bridge in a subprocess (`_serve`) whose web
server binds the chosen host only and whose zmq control socket always binds 127.0.0.1.
"""

from __future__ import annotations

import argparse
import atexit
import ipaddress
import os
import queue
import subprocess
import sys
import tempfile
import threading
from collections.abc import Sequence
from typing import Any

import tornado.ioloop
import tornado.web
import zmq

from planner.errors import InvalidValue, PlannerError
from planner.viz._meshcat import ViewerWindow, meshcat
from planner.viz._meshcat import zmqserver as zs
from planner.viz.page import inject_page_script

DEFAULT_HOST = "127.0.0.1"
_SERVER_START_TIMEOUT = 30.0  # [s]
_REPLY_TIMEOUT_MS = 60_000  # a zmq request unanswered this long means the server is gone
_PARENT_CHECK_MS = 1000  # how often the server looks for its parent

# The subprocess runs `_serve`; started with -c, not -m, because `planner.viz` imports this
# module, and `python -m planner.viz.server` would then run a second copy of it.
_ENTRY = "import sys; from planner.viz.server import _serve; raise SystemExit(_serve(sys.argv[1:]))"


def is_loopback(host: str) -> bool:
    """True if `host` names a loopback address only (127.0.0.0/8, ::1 or localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _url_host(host: str) -> str:
    """`host` as a URL spells it (IPv6 addresses in brackets)."""
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


class MeshcatServer:
    """A meshcat server subprocess whose web server listens on `host` only.

    The process is meshcat's own zmq/websocket bridge (`_serve`) with two changes: the
    web server binds `host` instead of every interface, and the zmq control socket binds
    127.0.0.1 whatever `host` is. It stops with `close()`, when this process exits, or
    when it notices that its parent has gone.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int | None = None):
        if port is not None and not (isinstance(port, int) and 0 < port < 65536):
            raise InvalidValue("port", f"expected a TCP port number, got {port!r}")
        self.host = host
        self._log = tempfile.TemporaryFile()
        args = [sys.executable, "-u", "-c", _ENTRY, "--host", host, "--parent", str(os.getpid())]
        if port is not None:
            args += ["--port", str(port)]
        self.process = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=self._log,
            stdin=subprocess.DEVNULL,
            start_new_session=True,  # a Ctrl-C in a notebook must not stop the viewer
        )
        atexit.register(self.close)
        info = self._handshake()
        self.zmq_url: str = info["zmq_url"]
        self.port = int(info["port"])
        self.web_url = f"http://{_url_host(host)}:{self.port}/static/"

    def _handshake(self) -> dict[str, str]:
        """Read the `key=value` lines the subprocess prints once it listens (`_serve`)."""
        lines: queue.Queue[str] = queue.Queue()

        def read() -> None:
            assert self.process.stdout is not None
            for raw in self.process.stdout:
                lines.put(raw.decode("utf-8", "replace").strip())
            lines.put("")

        threading.Thread(target=read, daemon=True).start()
        info: dict[str, str] = {}
        while "port" not in info:
            try:
                line = lines.get(timeout=_SERVER_START_TIMEOUT)
            except queue.Empty:
                line = ""
            if not line:
                tail = self._log_tail()  # before close(), which closes the log
                self.close()
                raise PlannerError(f"the meshcat server did not start: {tail}")
            key, _, value = line.partition("=")
            info[key] = value
        return info

    def _log_tail(self) -> str:
        self._log.seek(0)
        text = self._log.read().decode("utf-8", "replace").strip().splitlines()
        return " | ".join(text[-5:]) or f"exit code {self.process.poll()}"

    @property
    def running(self) -> bool:
        """True while the server process runs."""
        return self.process.poll() is None

    def visualizer(self) -> meshcat.Visualizer:
        """A meshcat `Visualizer` that draws on this server."""
        return meshcat.Visualizer(window=_Window(self))

    def close(self) -> None:
        """Stop the server process (idempotent)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        self._log.close()
        atexit.unregister(self.close)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.running else "stopped"
        return f"MeshcatServer({self.web_url!r}, {state})"


class _Window(ViewerWindow):
    """The client side of meshcat's window, talking to a `MeshcatServer`.

    `ViewerWindow.__init__` would start meshcat's own server (or print and re-query the
    URL); this one only connects.
    """

    def __init__(self, server: MeshcatServer):  # no super().__init__(): see above
        self.server_proc = None
        self.zmq_url = server.zmq_url
        self.web_url = server.web_url
        self.connect_zmq()

    def connect_zmq(self) -> None:
        """Connect the request socket, with a reply timeout so a dead server raises."""
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.connect(self.zmq_url)

    def close(self) -> None:
        """Close the socket."""
        self.zmq_socket.close(linger=0)


# -- the subprocess ---------------------------------------------------------------------


class _IndexHandler(tornado.web.RequestHandler):
    """Serves the viewer page with the page-options script, never cached."""

    def initialize(self, page: str) -> None:
        """Keep the page to serve (tornado passes the handler's keyword arguments)."""
        self.page = page

    def get(self) -> None:
        """Send the page."""
        self.set_header("Cache-Control", "no-store")
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.write(self.page)


class _HostApplication(tornado.web.Application):
    """An application whose `listen` binds one address, whatever the caller asks."""

    def __init__(self, handlers: list, address: str):
        super().__init__(handlers)
        self.address = address

    def listen(self, port: int, address: str | None = None, **kwargs: Any):
        """Listen on `port` of this application's address (`address` is ignored)."""
        return super().listen(port, address=self.address, **kwargs)


class _Bridge(zs.ZMQWebSocketBridge):
    """meshcat's bridge with its web server on its host only and zmq on 127.0.0.1."""

    def make_app(self) -> tornado.web.Application:
        """The web application: our index page, meshcat's static files, the websocket."""
        with open(os.path.join(zs.VIEWER_ROOT, zs.VIEWER_HTML), encoding="utf-8") as f:
            index = inject_page_script(f.read(), {})
        static = {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}
        return _HostApplication(
            [
                (r"/static/(?:index\.html)?", _IndexHandler, {"page": index}),
                (r"/static/(.*)", zs.StaticFileHandlerNoCache, static),
                (r"/", zs.WebSocketHandler, {"bridge": self}),
            ],
            self.host.strip("[]"),
        )

    def setup_zmq(self, url: str):
        """Bind the zmq socket on 127.0.0.1, at the port meshcat chose."""
        port = url.rsplit(":", 1)[1]
        return super().setup_zmq(f"tcp://127.0.0.1:{port}")


def _serve(argv: Sequence[str]) -> int:
    """The server subprocess: meshcat's bridge, listening on `--host` only.

    Prints `zmq_url=...` and `port=...` (the handshake `MeshcatServer` reads), then serves
    until terminated or, with `--parent`, until that process is no longer its parent.
    """
    parser = argparse.ArgumentParser(prog="planner.viz.server")
    parser.add_argument("--host", default=DEFAULT_HOST)
    parser.add_argument("--port", type=int)
    parser.add_argument("--parent", type=int)
    args = parser.parse_args(argv)

    bridge = _Bridge(host=args.host, port=args.port)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"port={bridge.fileserver_port}", flush=True)
    sys.stdout = open(os.devnull, "w")  # nobody reads the pipe from here on

    if args.parent:

        def check_parent() -> None:
            if os.getppid() != args.parent:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, _PARENT_CHECK_MS).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


__all__ = ["DEFAULT_HOST", "MeshcatServer", "is_loopback"]
