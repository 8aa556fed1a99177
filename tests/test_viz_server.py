"""The live meshcat server listens on loopback only unless asked otherwise, and goes away with
its owner."""

from __future__ import annotations

import ipaddress
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from planner import viz
from tests.conftest import ROOT, SCENES, default_sigint


def non_loopback_addresses() -> list[tuple[socket.AddressFamily, str]]:
    """This machine's addresses other than loopback and link-local (from `ip`, else routing)."""
    found: list[tuple[socket.AddressFamily, str]] = []
    try:
        out = subprocess.run(
            ["ip", "-o", "addr", "show"], capture_output=True, text=True, timeout=10
        ).stdout
    except (OSError, subprocess.SubprocessError):
        out = ""
    for line in out.splitlines():
        parts = line.split()
        for key, family in (("inet", socket.AF_INET), ("inet6", socket.AF_INET6)):
            if key in parts:
                addr = parts[parts.index(key) + 1].split("/")[0]
                ip = ipaddress.ip_address(addr)
                if not (ip.is_loopback or ip.is_link_local):
                    found.append((family, addr))
    if not any(f == socket.AF_INET for f, _ in found):
        try:  # the address the default route would use; connect() on UDP sends nothing
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.connect(("192.0.2.123", 9))
                addr = s.getsockname()[0]
            if not ipaddress.ip_address(addr).is_loopback:
                found.append((socket.AF_INET, addr))
        except OSError:
            pass
    return found


ADDRESSES = non_loopback_addresses()
needs_address = pytest.mark.skipif(not ADDRESSES, reason="this machine has no non-loopback address")


def reachable(family: socket.AddressFamily, addr: str, port: int) -> bool:
    """True if a TCP connection to addr:port is accepted."""
    try:
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.settimeout(3)
            s.connect((addr, port))
        return True
    except OSError:
        return False


def zmq_port(server: viz.MeshcatServer) -> int:
    return int(server.zmq_url.rsplit(":", 1)[1])


def get(url: str) -> tuple[int, str]:
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.status, r.read().decode("utf-8", "replace")


@needs_address
def test_live_server_is_not_reachable_from_other_addresses():
    with viz.MeshcatServer() as server:
        assert server.host == "127.0.0.1"
        assert server.web_url == f"http://127.0.0.1:{server.port}/static/"
        status, page = get(server.web_url)
        assert status == 200 and "MeshCat.Viewer" in page and "plannerViz" in page
        assert reachable(socket.AF_INET, "127.0.0.1", server.port)
        for family, addr in ADDRESSES:
            assert not reachable(family, addr, server.port), f"web server reachable on {addr}"
            assert not reachable(family, addr, zmq_port(server)), f"zmq reachable on {addr}"
    assert not reachable(socket.AF_INET, "127.0.0.1", server.port)  # closed with the block


@needs_address
def test_other_host_is_reachable_and_warns(panda):
    # The same probe sees a server that listens on every IPv4 address: the check above
    # can fail. The zmq control socket stays on loopback even then.
    with pytest.warns(UserWarning, match="anyone who can reach this machine"):
        viewer = viz.show(panda, host="0.0.0.0")
    with viewer:
        port = viewer.server.port
        v4 = [(f, a) for f, a in ADDRESSES if f == socket.AF_INET]
        if not v4:
            pytest.skip("no non-loopback IPv4 address")
        for family, addr in v4:
            assert reachable(family, addr, port)
            status, _ = get(f"http://{addr}:{port}/static/")
            assert status == 200
            assert not reachable(family, addr, zmq_port(viewer.server))


def test_server_stops_when_its_owner_dies():
    code = (
        "from planner import viz; s = viz.MeshcatServer(); print(s.port, flush=True); "
        "import time; time.sleep(60)"
    )
    owner = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, cwd=ROOT
    )
    try:
        port = int(owner.stdout.readline())
        assert reachable(socket.AF_INET, "127.0.0.1", port)
    finally:
        owner.kill()  # no atexit, no cleanup: the server must notice by itself
        owner.wait()
    deadline = time.monotonic() + 10
    while reachable(socket.AF_INET, "127.0.0.1", port) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not reachable(socket.AF_INET, "127.0.0.1", port)


def test_cli_prints_the_url_serves_on_loopback_and_stops_on_ctrl_c(tmp_path):
    result = tmp_path / "result.json"
    path = [
        [0.981, 0.381, -0.849, -2.047, -2.89, 2.438, 0.879],
        [-0.207, 0.222, -0.269, -1.571, -1.126, 3.666, -1.223],
    ]
    result.write_text(json.dumps({"solved": True, "path": path}))
    cmd = [
        sys.executable,
        "-m",
        "planner",
        "view",
        os.path.join(SCENES, "panda_shelf.yaml"),
        "--path",
        str(result),
    ]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        preexec_fn=default_sigint,
    )
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:") and "/static/#target=" in url, url
        port = int(url.split(":")[2].split("/")[0])
        status, page = get(url)
        assert status == 200 and "plannerViz" in page
        for family, addr in ADDRESSES:
            assert not reachable(family, addr, port)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "press Ctrl-C to stop" in proc.stderr.read()
    assert not reachable(socket.AF_INET, "127.0.0.1", port)
