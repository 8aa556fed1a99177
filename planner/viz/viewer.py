"""Meshcat playback: a robot, its world and a planned path, in a live viewer or one HTML file.

What is drawn, as meshcat scene-tree groups under ``/meshcat/planner``:

- ``robot``: the robot's visual meshes, animated along the path (meshcat's play, pause
  and time scrubber are under *Animations* in the controls panel);
- ``obstacles``: the world's obstacles in their colours;
- ``ghosts``: translucent copies of the robot at the start (green) and the goal
  (orange), and at every goal configuration a goal offers (one per IK family);
- ``trace``: the path of the tip frame (a thin tube: WebGL draws lines 1 px wide);
- ``goal``: target frames of pose goals (triads) and Task Space Regions (boxes);
- ``constraints``: the frames constraints act on, riding along with the robot.

Goals, constraints and results are read through documented attributes, so new types
are drawn without touching this module (`goal_markers`, `constraint_markers`,
`result_goal_configurations`):

- ``goal.q`` (dof,): a goal configuration, drawn as the goal ghost;
- ``goal.configurations`` (K, dof): goal configurations, drawn as ghosts ``goal_<k>``;
  ``goal_configurations`` of the result (in ``PlanResult.extras`` or the JSON, as `plan()`
  reports them for pose goals): one ghost ``family_<label>`` per IK family;
- ``goal.pose`` (4, 4) or ``goal.poses`` (K, 4, 4): target frames T_world_target
  (`planner.planning.goals.PoseGoal`); ``goal.T_world_w`` with ``goal.bounds`` (6, 2): a Task
  Space Region, drawn as its frame and the box of its position bounds (`TSRGoal`);
  ``goal.alternatives``: each alternative drawn (`GoalSet`);
- ``constraint.frame`` (a name) or ``constraint.frame_id`` (an index): the link a
  task-space constraint acts on, drawn as a triad riding with the robot, with
  ``constraint.axis`` (3,) in that frame drawn as a line (the kept tool axis of an
  `AxisConstraint`); stacks are drawn member by member (``constraint.blocks``).

The same page runs live and saved. Options in the URL fragment: ``#t=1.5`` pauses the
animation at 1.5 s, ``#hide=ghosts,trace`` hides groups, ``#target=x,y,z`` and
``#camera=x,y,z`` set the view (world coordinates [m]).

The live viewer runs meshcat's zmq/websocket bridge in a subprocess whose web server
listens on one address only, loopback by default (meshcat 0.3.2's own server listens on
every interface); its zmq control socket always binds 127.0.0.1.

This is the only module that imports meshcat.
"""

from __future__ import annotations

import atexit
import base64
import ipaddress
import json
import math
import os
import pathlib
import queue
import re
import sqlite3
import subprocess
import sys
import tempfile
import threading
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

with warnings.catch_warnings():  # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from meshcat.visualizer import ViewerWindow

from planner.errors import (
    InvalidValue,
    PlannerError,
    ResultFileError,
    ResultsDatabaseError,
    RunNotFound,
)
from planner.world.shapes import Box, Cylinder, Mesh, Sphere
from planner.world.world import Obstacle, World

from planner.kinematics.kinematics import Kinematics

if TYPE_CHECKING:
    from planner.model.robot import Robot
    from planner.planning.problem import Problem

__all__ = [
    "ConstraintMarker",
    "DEFAULT_HOST",
    "GoalMarkers",
    "MeshcatServer",
    "StoredRun",
    "Viewer",
    "constraint_markers",
    "find_chromium",
    "geometry_object",
    "goal_markers",
    "is_loopback",
    "load_result_file",
    "obstacle_object",
    "path_from_result",
    "problem_of_run",
    "result_goal_configurations",
    "read_run",
    "save_html",
    "screenshot",
    "show",
]

DEFAULT_HOST = "127.0.0.1"
FPS = 30  # animation key frames per second
ROOT = "planner"  # scene-tree group of everything drawn here, under /meshcat
GROUPS = ("robot", "obstacles", "ghosts", "trace", "goal", "constraints")

OBSTACLE_RGBA = (0.65, 0.65, 0.7, 1.0)
START_RGBA = (0.2, 0.8, 0.3, 0.25)
GOAL_RGBA = (1.0, 0.55, 0.1, 0.25)
FAMILY_RGBA = (1.0, 0.8, 0.2, 0.2)
REGION_RGBA = (1.0, 0.55, 0.1, 0.15)
TRACE_RGBA = (0.85, 0.1, 0.45, 1.0)
AXIS_RGBA = (0.1, 0.5, 1.0, 1.0)

CAMERA_FOV = 75.0  # [deg] vertical field of view of meshcat's default camera
VIEW_DIRECTION = (-1.0, -0.5, 0.9)  # from the scene centre towards the camera
_SERVER_START_TIMEOUT = 30.0  # [s]
_REPLY_TIMEOUT_MS = 60_000  # a zmq request unanswered this long means the server is gone


# -- server ---------------------------------------------------------------------------


def is_loopback(host: str) -> bool:
    """True if `host` names a loopback address only (127.0.0.0/8, ::1 or localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _url_host(host: str) -> str:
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
        args = [
            sys.executable,
            "-u",
            "-m",
            "planner.viz.viewer",
            "--serve",
            "--host",
            host,
            "--parent",
            str(os.getpid()),
        ]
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
                self.close()
                raise PlannerError(f"the meshcat server did not start: {self._log_tail()}")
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
        import zmq

        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.connect(self.zmq_url)

    def close(self) -> None:
        """Close the socket."""
        self.zmq_socket.close(linger=0)


def _serve(argv: Sequence[str]) -> int:
    """The server subprocess: meshcat's bridge, listening on `--host` only."""
    import argparse

    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver as zs

    parser = argparse.ArgumentParser(prog="python -m planner.viz.viewer --serve")
    parser.add_argument("--serve", action="store_true")
    parser.add_argument("--host", default=DEFAULT_HOST)
    parser.add_argument("--port", type=int)
    parser.add_argument("--parent", type=int)
    args = parser.parse_args(argv)

    with open(os.path.join(zs.VIEWER_ROOT, zs.VIEWER_HTML), encoding="utf-8") as f:
        index = inject_page_script(f.read(), {})

    class IndexHandler(tornado.web.RequestHandler):
        def get(self) -> None:
            self.set_header("Cache-Control", "no-store")
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write(index)

    class HostApplication(tornado.web.Application):
        """An application whose `listen` binds one address, whatever the caller asks."""

        def __init__(self, handlers: list, address: str):
            super().__init__(handlers)
            self.address = address

        def listen(self, port: int, address: str | None = None, **kwargs: Any):
            return super().listen(port, address=self.address, **kwargs)

    class Bridge(zs.ZMQWebSocketBridge):
        def make_app(self) -> tornado.web.Application:
            static = {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}
            return HostApplication(
                [
                    (r"/static/(?:index\.html)?", IndexHandler),
                    (r"/static/(.*)", zs.StaticFileHandlerNoCache, static),
                    (r"/", zs.WebSocketHandler, {"bridge": self}),
                ],
                self.host.strip("[]"),
            )

        def setup_zmq(self, url: str):
            port = url.rsplit(":", 1)[1]
            return super().setup_zmq(f"tcp://127.0.0.1:{port}")

    bridge = Bridge(host=args.host, port=args.port)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"port={bridge.fileserver_port}", flush=True)
    sys.stdout = open(os.devnull, "w")  # nobody reads the pipe from here on

    if args.parent:

        def check_parent() -> None:
            if os.getppid() != args.parent:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, 1000).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


# -- the page script --------------------------------------------------------------------

_VIEWER_STATEMENT = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'

_PAGE_SCRIPT = """
(function (viewer, defaults) {
  // planner.viz.viewer page options from the URL fragment: #t=1.5&hide=ghosts,trace&target=x,y,z
  function options() {
    const o = {t: null, hide: [], target: defaults.target || null, camera: null};
    for (const part of location.hash.replace(/^#/, "").split("&")) {
      const [k, v] = part.split("=");
      if (!v) continue;
      if (k === "t") o.t = parseFloat(v);
      if (k === "hide") o.hide = v.split(",");
      if (k === "target" || k === "camera") o[k] = v.split(",").map(parseFloat);
    }
    return o;
  }
  const three = (p) => [p[0], p[2], -p[1]];  // meshcat's world is z-up, three.js y-up
  let opts = options();
  function applyView() {
    if (opts.target) viewer.controls.target.set(...three(opts.target));
    if (opts.camera) viewer.camera.position.set(...three(opts.camera));
    viewer.controls.update();
    applyHide();
  }
  function applyHide() {
    for (const name of opts.hide) {
      viewer.scene_tree.find(["meshcat", "%ROOT%", name]).set_property("visible", false);
    }
    viewer.set_dirty();
  }
  function applyTime() {
    const a = viewer.animator;
    if (opts.t === null || isNaN(opts.t) || a.actions.length === 0) return;
    a.pause();
    // three.js writes an animated value only when it differs from the one it wrote last;
    // commands that set transforms after the animation loaded would go unnoticed, so
    // restart the actions (they re-read the scene) before seeking.
    for (const action of a.actions) { action.stop(); action.play(); }
    a.seek(opts.t);
    a.display_progress(opts.t);
  }
  const status = {commands: 0, failed: 0, expected: defaults.commands || null, ready: false};
  window.plannerViz = status;
  const handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) {
    try {
      handle(bytes);
    } catch (e) {
      status.failed += 1;
      console.error("planner-viz: a scene command failed: " + e);
    }
    status.commands += 1;
    applyHide();
    applyTime();
    if (status.expected !== null && status.commands >= status.expected && !status.ready) {
      status.ready = true;
      applyView();
      applyTime();
      document.body.setAttribute("data-planner-ready", "1");
      console.log("planner-viz: ready, " + status.commands + " commands, " + status.failed +
                  " failed, t=" + opts.t);
    }
  };
  // Saved pages run their commands in order while the page loads (no fetch() timing).
  window.plannerCommand = function (base64) {
    const text = atob(base64);
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  };
  window.addEventListener("hashchange", () => { opts = options(); applyView(); applyTime(); });
  applyView();
})(viewer, %DEFAULTS%);
"""


_FETCH_COMMAND = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)


def _inline_commands(page: str) -> tuple[str, int]:
    """Make a saved page's `fetch()`-wrapped commands plain calls; return it and their count."""
    page, n = _FETCH_COMMAND.subn(lambda m: f'plannerCommand("{m.group(1)}");', page)
    if n == 0 and 'fetch("data:' in page:
        raise PlannerError("the meshcat page has an unexpected layout (meshcat version?)")
    return page, n


def inject_page_script(page: str, defaults: Mapping[str, Any]) -> str:
    """Add the page-options script right after meshcat creates its viewer in `page`.

    `defaults` may hold `target` ([x, y, z] world) and `commands` (how many commands
    the page holds; the page logs "planner-viz: ready" once it has run them all).
    """
    if _VIEWER_STATEMENT not in page:
        raise PlannerError("the meshcat page has an unexpected layout (meshcat version?)")
    script = _PAGE_SCRIPT.replace("%ROOT%", ROOT)
    script = script.replace("%DEFAULTS%", json.dumps(dict(defaults)))
    return page.replace(_VIEWER_STATEMENT, _VIEWER_STATEMENT + script, 1)


# -- meshcat objects --------------------------------------------------------------------


def _rgb_int(rgba: Sequence[float]) -> int:
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgba[:3])
    return (r << 16) + (g << 8) + b


def _material(rgba: Sequence[float], **kwargs: Any) -> mg.MeshPhongMaterial:
    alpha = float(rgba[3]) if len(rgba) > 3 else 1.0
    if alpha < 1.0:
        kwargs.setdefault("depthWrite", False)  # translucent ghosts must not hide each other
    return mg.MeshPhongMaterial(
        color=_rgb_int(rgba), opacity=alpha, transparent=alpha < 1.0, **kwargs
    )


def _column_major(T: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(T, dtype=float).flatten(order="F")]


class _Object(mg.Mesh):
    """A meshcat mesh object with an intrinsic transform (scale, axis change) of its own."""

    def __init__(
        self, geometry: mg.Geometry, material: mg.Material, matrix: np.ndarray | None = None
    ):
        super().__init__(geometry, material)
        self.matrix = np.eye(4) if matrix is None else np.asarray(matrix, dtype=float)

    def lower(self) -> dict[str, Any]:
        data = super().lower()
        data["object"]["matrix"] = _column_major(self.matrix @ self.geometry.intrinsic_transform())
        return data


class _ColladaObject(mg.Mesh):
    """A Collada file drawn with its own materials, textures embedded as data URIs.

    meshcat's `DaeMeshGeometry` takes one material for the whole mesh; three.js reads
    the file's own materials from a `_meshfile_object`, which this lowers to.
    """

    def __init__(self, path: str, scale: Sequence[float] = (1.0, 1.0, 1.0)):
        mg.SceneElement.__init__(self)  # an Object for `set_object`, without geometry or material
        with open(path, encoding="utf-8") as f:
            self.text = f.read()
        self.matrix = np.diag([*map(float, scale), 1.0])
        self.resources = _collada_images(path)

    def lower(self) -> dict[str, Any]:
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "object": {
                "uuid": self.uuid,
                "type": "_meshfile_object",
                "format": "dae",
                "data": self.text,
                "resources": self.resources,
                "matrix": _column_major(self.matrix),
            },
        }


_IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def _collada_images(path: str) -> dict[str, str]:
    """The texture images a Collada file names, as data URIs keyed by the name it uses."""
    out: dict[str, str] = {}
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        return out
    folder = os.path.dirname(path)
    for library in (el for el in root.iter() if el.tag.endswith("library_images")):
        for el in library.iter():
            if not el.tag.endswith("init_from") or not el.text:
                continue
            name = el.text.strip()
            file = name if os.path.isabs(name) else os.path.join(folder, name)
            mime = _IMAGE_TYPES.get(os.path.splitext(file)[1].lower())
            if mime and os.path.isfile(file):
                with open(file, "rb") as f:
                    out[name] = f"data:{mime};base64,{base64.b64encode(f.read()).decode('ascii')}"
    return out


def _mesh_file_geometry(path: str) -> mg.Geometry | None:
    """A meshcat geometry straight from an STL, OBJ or DAE file (others: None)."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".stl":
        return mg.StlMeshGeometry.from_file(path)
    if ext == ".obj":
        return mg.ObjMeshGeometry.from_file(path)
    if ext == ".dae":
        return mg.DaeMeshGeometry.from_file(path)
    return None


def _triangles(geom: Any) -> mg.TriangularMeshGeometry | None:
    """A triangle mesh geometry from a coal BVH model (None if it has no triangles)."""
    if getattr(geom, "num_tris", 0) <= 0:
        return None
    vertices = np.asarray(geom.vertices(), dtype=float)
    triangles = (geom.tri_indices(i) for i in range(geom.num_tris))
    return mg.TriangularMeshGeometry(vertices, np.array([[t[0], t[1], t[2]] for t in triangles]))


def _rot_x_90() -> np.ndarray:
    """Rotation taking meshcat's cylinders (along y) to ours and coal's (along z)."""
    T = np.eye(4)
    T[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]
    return T


def _capsule(radius: float, length: float, n: int = 24) -> mg.TriangularMeshGeometry:
    """A capsule along z: a cylinder of `length` [m] with hemispherical caps."""
    rings = []
    half = n // 2
    for i in range(half + 1):  # bottom cap, pole to equator, then top cap
        a = -math.pi / 2 + (math.pi / 2) * i / half
        rings.append((radius * math.cos(a), -length / 2 + radius * math.sin(a)))
    for i in range(half + 1):
        a = (math.pi / 2) * i / half
        rings.append((radius * math.cos(a), length / 2 + radius * math.sin(a)))
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    verts = np.array([[r * np.cos(p), r * np.sin(p), z] for r, z in rings for p in phi])
    return mg.TriangularMeshGeometry(verts, _ring_faces(len(rings), n))


def _ring_faces(rings: int, sides: int) -> np.ndarray:
    """Triangles (M, 3) joining consecutive rings of `sides` vertices each, stored ring by ring."""
    faces = []
    for i in range(rings - 1):
        for j in range(sides):
            a, b = i * sides + j, i * sides + (j + 1) % sides
            faces += [[a, b, b + sides], [a, b + sides, a + sides]]
    return np.array(faces)


def geometry_object(g: Any, rgba: Sequence[float] | None = None) -> mg.Object | None:
    """A meshcat object for a Pinocchio `GeometryObject`; `rgba` overrides its colours.

    Mesh files (DAE with their own materials unless `rgba` is given, STL, OBJ), coal
    primitives (box, sphere, ellipsoid, cylinder, capsule), else the triangles of the
    loaded BVH. None if nothing of these applies.
    """
    import coal

    geom = g.geometry
    colour = tuple(rgba) if rgba is not None else tuple(float(c) for c in g.meshColor)
    if isinstance(geom, coal.Box):
        return _Object(mg.Box(2.0 * np.asarray(geom.halfSide)), _material(colour))
    if isinstance(geom, coal.Sphere):
        return _Object(mg.Sphere(float(geom.radius)), _material(colour))
    if isinstance(geom, coal.Ellipsoid):
        return _Object(mg.Ellipsoid(np.asarray(geom.radii)), _material(colour))
    if isinstance(geom, coal.Cylinder):
        cylinder = mg.Cylinder(2.0 * float(geom.halfLength), float(geom.radius))
        return _Object(cylinder, _material(colour), _rot_x_90())
    if isinstance(geom, coal.Capsule):
        capsule = _capsule(float(geom.radius), 2.0 * float(geom.halfLength))
        return _Object(capsule, _material(colour))
    path = g.meshPath
    if path and os.path.isfile(path):
        scale = [float(s) for s in g.meshScale]
        if path.lower().endswith(".dae") and rgba is None and not g.overrideMaterial:
            return _ColladaObject(path, scale)
        file_geometry = _mesh_file_geometry(path)
        if file_geometry is not None:
            return _Object(file_geometry, _material(colour), np.diag([*scale, 1.0]))
    tris = _triangles(geom)
    return _Object(tris, _material(colour)) if tris is not None else None


def obstacle_object(o: Obstacle) -> mg.Object:
    """A meshcat object for an obstacle, in its colour (grey if it has none)."""
    s = o.shape
    material = _material(o.color or OBSTACLE_RGBA)
    if isinstance(s, Box):
        return _Object(mg.Box(list(s.size)), material)
    if isinstance(s, Sphere):
        return _Object(mg.Sphere(s.radius), material)
    if isinstance(s, Cylinder):
        return _Object(mg.Cylinder(s.length, s.radius), material, _rot_x_90())
    if isinstance(s, Mesh):
        scale = np.diag([*map(float, s.scale), 1.0])
        file_geometry = _mesh_file_geometry(s.path)
        if file_geometry is not None:
            return _Object(file_geometry, material, scale)
        import coal

        tris = _triangles(coal.MeshLoader().load(s.path))
        if tris is not None:
            return _Object(tris, material, scale)
    raise InvalidValue(f"obstacle '{o.name}'", f"cannot draw shape {s!r}")


def _tube(points: np.ndarray, radius: float, sides: int = 8) -> mg.TriangularMeshGeometry | None:
    """A tube of `radius` [m] along a polyline (M, 3): a line that WebGL draws wider than 1 px."""
    keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-6]
    p = points[keep]
    if len(p) < 2:
        return None
    tangents = np.gradient(p, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normal = np.cross(tangents[0], [0.0, 0.0, 1.0])
    if np.linalg.norm(normal) < 1e-6:
        normal = np.cross(tangents[0], [1.0, 0.0, 0.0])
    rings = []
    phi = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    cos, sin = np.cos(phi), np.sin(phi)
    for point, t in zip(p, tangents, strict=True):
        normal = normal - t * (normal @ t)  # parallel transport of the ring's frame
        normal /= np.linalg.norm(normal)
        binormal = np.cross(t, normal)
        rings.append(point + radius * (np.outer(cos, normal) + np.outer(sin, binormal)))
    return mg.TriangularMeshGeometry(np.concatenate(rings), _ring_faces(len(p), sides))


# -- goals, constraints, paths ----------------------------------------------------------


@dataclass
class GoalMarkers:
    """What a goal asks to be drawn: configurations (ghosts), frames (triads), regions (boxes)."""

    q: np.ndarray | None = None  # (dof,) the goal configuration
    configurations: list[np.ndarray] = field(default_factory=list)  # (dof,) each: IK families
    poses: list[np.ndarray] = field(default_factory=list)  # (4, 4) each, T_world_target
    regions: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)  # (T, size (3,))


def goal_markers(goal: Any) -> GoalMarkers:
    """Read what a goal (or each of its `alternatives`) offers to draw.

    Attributes read, each optional: `q` (dof,); `configurations` (K, dof); `pose` (4, 4)
    and `poses` (K, 4, 4); a Task Space Region's `T_world_w` (4, 4) with `bounds` (6, 2)
    (its x, y, z bounds become a box in the region's frame, which is drawn as a triad).
    """
    out = GoalMarkers()
    if goal is None:
        return out
    if isinstance(goal, np.ndarray | list | tuple):
        out.q = np.asarray(goal, dtype=float).reshape(-1)
        return out
    for g in getattr(goal, "alternatives", None) or (goal,):
        q = getattr(g, "q", None)
        if q is not None and out.q is None:
            out.q = np.asarray(q, dtype=float).reshape(-1)
        for c in getattr(g, "configurations", None) or ():
            out.configurations.append(np.asarray(c, dtype=float).reshape(-1))
        if getattr(g, "pose", None) is not None:
            out.poses.append(np.asarray(g.pose, dtype=float).reshape(4, 4))
        for T in getattr(g, "poses", None) or ():
            out.poses.append(np.asarray(T, dtype=float).reshape(4, 4))
        T_world_w, bounds = getattr(g, "T_world_w", None), getattr(g, "bounds", None)
        if T_world_w is not None and bounds is not None:
            T_world_w = np.asarray(T_world_w, dtype=float).reshape(4, 4)
            b = np.asarray(bounds, dtype=float).reshape(6, 2)[:3]
            T_box = T_world_w.copy()
            T_box[:3, 3] = T_world_w[:3, :3] @ b.mean(axis=1) + T_world_w[:3, 3]
            out.regions.append((T_box, np.maximum(b[:, 1] - b[:, 0], 0.002)))
            out.poses.append(T_world_w)
    return out


def result_goal_configurations(result: Any) -> list[tuple[str, np.ndarray]]:
    """(label, q) of the goal configurations a result reports, one per IK family.

    Read from `goal_configurations`: a key of a result mapping (`planner plan --json`), an
    attribute, or a key of `result.extras` (where `plan()` puts it for pose goals). Each
    entry is a configuration (dof,) or a mapping `{"q": (dof,), "family": label}`; the
    first configuration of each family is kept.
    """
    if result is None or isinstance(result, np.ndarray | list | tuple):
        return []
    if isinstance(result, Mapping):
        found = result.get("goal_configurations")
    else:
        found = getattr(result, "goal_configurations", None)
        if found is None:
            found = (getattr(result, "extras", None) or {}).get("goal_configurations")
    out: dict[str, np.ndarray] = {}
    for k, entry in enumerate(found or ()):
        if isinstance(entry, Mapping):
            label, q = str(entry.get("family", k)), entry.get("q")
        else:
            label, q = str(k), entry
        if q is not None and label not in out:
            out[label] = np.asarray(q, dtype=float).reshape(-1)
    return list(out.items())


@dataclass(frozen=True)
class ConstraintMarker:
    """A frame a constraint acts on (a link of the robot) and the axis it keeps, if any."""

    frame: str
    axis: np.ndarray | None = None  # (3,) unit, in `frame`


def constraint_markers(constraint: Any, robot: Robot | None = None) -> list[ConstraintMarker]:
    """The frames a constraint (or each member of a stack, from `blocks`) acts on.

    Attributes read: `frame` (a frame name) or `frame_id` (a frame index of `robot`), and
    `axis` (3,) in that frame, optional. Members that name no frame are left out.
    """
    blocks = getattr(constraint, "blocks", None)
    members = [b[2] for b in blocks] if blocks else [constraint]
    out = []
    for c in members:
        frame = getattr(c, "frame", None)
        fid = getattr(c, "frame_id", None)
        if not isinstance(frame, str) and isinstance(fid, int) and robot is not None:
            frame = robot.model.frames[fid].name
        if not isinstance(frame, str):
            continue
        axis = getattr(c, "axis", None)
        if axis is not None:
            axis = np.asarray(axis, dtype=float).reshape(3)
            norm = float(np.linalg.norm(axis))
            axis = axis / norm if norm > 0 else None
        out.append(ConstraintMarker(frame, axis))
    return out


def path_from_result(result: Any, robot: Robot) -> np.ndarray | None:
    """The path (N, dof) of a `PlanResult`, a result mapping (`planner plan --json`) or an array.

    Columns are reordered to the robot's joint order when the result names its joints;
    None for an empty path (no solution).
    """
    if result is None:
        return None
    if isinstance(result, Mapping):
        path, names = result.get("path"), result.get("joint_names")
    elif isinstance(result, np.ndarray | list | tuple):
        path, names = result, None
    else:
        path, names = getattr(result, "path", None), getattr(result, "joint_names", None)
    if path is None:
        raise InvalidValue("result", "has no path")
    try:
        path = np.array(path, dtype=float)
    except (TypeError, ValueError):
        raise InvalidValue("result path", "not a list of configurations (numbers)") from None
    if path.size == 0:
        return None
    if path.ndim != 2:
        raise InvalidValue("result path", f"expected shape (N, {robot.dof}), got {path.shape}")
    if names is not None:
        names = [str(n) for n in names]
        if len(names) != path.shape[1]:
            raise InvalidValue("result", f"{len(names)} joint names for {path.shape[1]} columns")
        if names != robot.joint_names:
            missing = sorted(set(robot.joint_names) - set(names))
            if missing:
                raise InvalidValue("result", f"path lacks joint(s) {', '.join(missing)}")
            path = path[:, [names.index(n) for n in robot.joint_names]]
    if path.shape[1] != robot.dof:
        names = ", ".join(robot.joint_names)
        raise InvalidValue(
            "result path", f"expected {robot.dof} columns ({names}), got {path.shape[1]}"
        )
    if not np.all(np.isfinite(path)):
        raise InvalidValue("result path", "holds non-finite values")
    return path


def load_result_file(path: str | os.PathLike) -> dict[str, Any]:
    """Read a `planner plan --json` file: a mapping with `path` (N, dof) and `joint_names`."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except FileNotFoundError:
        raise ResultFileError(path, "file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ResultFileError(path, f"not a JSON result file ({e})") from None
    if not isinstance(data, Mapping) or "path" not in data:
        raise ResultFileError(
            path, "expected a JSON object with a 'path' (as `planner plan --json` writes)"
        )
    return dict(data)


def _path_length(robot: Robot, path: np.ndarray) -> float:
    """Joint-space length [rad] of a path (N, dof) (continuous joints the short way round)."""
    return float(np.linalg.norm(robot.difference(path[:-1], path[1:]), axis=1).sum())


def _sample_path(robot: Robot, path: np.ndarray, count: int) -> np.ndarray:
    """`count` configurations (count, dof) evenly spaced in joint-space arc length along `path`."""
    if len(path) == 1:
        return np.repeat(path, count, axis=0)
    seg = robot.difference(path[:-1], path[1:])
    lengths = np.linalg.norm(seg, axis=1)
    knots = np.r_[0.0, np.cumsum(lengths)]
    s = np.linspace(0.0, knots[-1], count)
    i = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(path) - 2)
    frac = (s - knots[i]) / np.where(lengths[i] > 0, lengths[i], 1.0)
    return robot.wrap(path[i] + np.clip(frac, 0.0, 1.0)[:, None] * seg[i])


# -- the viewer -------------------------------------------------------------------------


class _Poser:
    """World poses of a geometry model's objects for planning vectors, through `Robot`'s FK."""

    def __init__(self, robot: Robot, model: Any):
        self.robot = robot
        self.kin = Kinematics(robot)
        self.objects = list(model.geometryObjects)
        self.names = _unique_names([g.name for g in self.objects])

    def poses(self, q: np.ndarray) -> list[np.ndarray]:
        """T_world_geometry (4, 4) of every object at `q` (placements are in the parent joint)."""
        self.kin.update(q)
        oMi = self.kin.data.oMi
        return [oMi[g.parentJoint].homogeneous @ g.placement.homogeneous for g in self.objects]


def _node_name(name: str) -> str:
    """A scene-tree node name: no '/' (meshcat's path separator)."""
    return name.replace("/", "_") or "_"


def _unique_names(names: Sequence[str]) -> list[str]:
    out: list[str] = []
    for n in names:
        base = _node_name(n)
        name, k = base, 1
        while name in out:
            name, k = f"{base}_{k}", k + 1
        out.append(name)
    return out


def _default_view(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(camera, target) world positions [m] that frame `points` (K, 3) from `VIEW_DIRECTION`."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.3)
    d = np.asarray(VIEW_DIRECTION) / np.linalg.norm(VIEW_DIRECTION)
    distance = radius / math.sin(math.radians(CAMERA_FOV) / 2) * 0.7
    return target + distance * d, target


class Viewer:
    """A meshcat scene of one robot, its world and optionally a path; `show` returns one.

    `url` is the live page (open it in a browser; in a notebook the viewer displays it);
    `vis` is the meshcat `Visualizer`, for drawing more; `save_html` writes the scene as
    one self-contained page. `close()` stops the server, as does leaving a `with` block.
    """

    def __init__(self, server: MeshcatServer):
        self.server = server
        self.vis = meshcat.Visualizer(window=_Window(server))
        self.root = self.vis[ROOT]
        self.robot: Robot | None = None
        self.name = ""
        self.path: np.ndarray | None = None  # (N, dof) the path being played
        self.duration = 0.0  # [s] of the animation (0: no animation)
        self.frames = np.zeros((0, 0))  # (n, dof) key-frame configurations, 1/FPS s apart
        self.camera = np.array([2.0, -1.5, 1.5])  # [m] world position of the camera
        self.target = np.zeros(3)  # [m] world point the camera looks at

    @property
    def url(self) -> str:
        """The live page, with this scene's view target in its fragment."""
        return f"{self.server.web_url}#target={','.join(f'{v:.9g}' for v in self.target)}"

    # -- drawing --

    def draw(
        self,
        robot: Robot,
        world: World,
        *,
        path: np.ndarray | None = None,
        start: np.ndarray | None = None,
        goal: Any = None,
        constraints: Sequence[Any] = (),
        goal_configurations: Sequence[tuple[str, np.ndarray]] = (),
        duration: float | None = None,
        tip_frame: str | None = None,
        ghosts: Literal["collision", "visual"] = "collision",
        camera: Sequence[float] | None = None,
        target: Sequence[float] | None = None,
        name: str = "",
    ) -> None:
        """Draw everything, replacing what was drawn before; see `show` for the arguments.

        `goal_configurations` adds (label, q) ghosts to the goal's own (`show` passes the
        result's, see `result_goal_configurations`).
        """
        if ghosts not in ("collision", "visual"):
            raise InvalidValue("ghosts", f"expected 'collision' or 'visual', got {ghosts!r}")
        if self.duration:
            self.vis.set_animation(Animation(), play=False)  # drop the previous animation
        self.root.delete()
        self.vis["/Grid"].set_property("visible", False)  # the obstacles give the scale
        self.robot, self.name = robot, name
        self.duration, self.frames = 0.0, np.zeros((0, robot.dof))
        self.path = None if path is None or len(path) == 0 else np.asarray(path, dtype=float)
        markers = goal_markers(goal)
        if self.path is not None:
            start = self.path[0] if start is None else start
            markers.q = self.path[-1] if markers.q is None else markers.q
        q_show = next((q for q in (start, markers.q) if q is not None), robot.neutral())
        q_show = robot.as_configuration(q_show, "start")

        visual = _Poser(robot, robot.visual_model)
        points = [self._draw_obstacles(world), self._draw_robot(visual, q_show)]
        points.append(self._draw_ghosts(robot, start, markers, goal_configurations, ghosts))
        for k, T in enumerate(markers.poses):
            self.root["goal"][f"pose_{k}"].set_object(mg.triad(0.12))
            self.root["goal"][f"pose_{k}"].set_transform(T)
            points.append(T[None, :3, 3])
        for k, (T, size) in enumerate(markers.regions):
            region = _Object(mg.Box(size), _material(REGION_RGBA))
            self.root["goal"][f"region_{k}"].set_object(region)
            self.root["goal"][f"region_{k}"].set_transform(T)
        frames = self._draw_constraints(robot, constraints, q_show)
        if self.path is not None:
            points.append(self._draw_trace(robot, tip_frame or robot.tip_frame))
            self._animate(visual, frames, duration)
        self._frame_view(np.concatenate(points), camera, target)

    def _draw_obstacles(self, world: World) -> np.ndarray:
        """Draw the obstacles; return points bounding them (K, 3)."""
        points = [np.zeros((1, 3))]
        for o in world.obstacles:
            node = self.root["obstacles"][_node_name(o.name)]
            node.set_object(obstacle_object(o))
            node.set_transform(o.pose)
            points.append(_obstacle_corners(o))
        return np.concatenate(points)

    def _draw_robot(self, visual: _Poser, q: np.ndarray) -> np.ndarray:
        """Draw the visual meshes at `q`; return the geometries' positions (K, 3)."""
        poses = visual.poses(q)
        for g, n, T in zip(visual.objects, visual.names, poses, strict=True):
            obj = geometry_object(g)
            if obj is None:
                warnings.warn(f"cannot draw visual geometry '{g.name}'", stacklevel=3)
                continue
            self.root["robot"][n].set_object(obj)
            self.root["robot"][n].set_transform(T)
        return np.array([T[:3, 3] for T in poses])

    def _draw_ghosts(
        self,
        robot: Robot,
        start: Any,
        markers: GoalMarkers,
        labelled: Sequence[tuple[str, np.ndarray]],
        geometry: Literal["collision", "visual"],
    ) -> np.ndarray:
        """Draw the start, goal and goal-configuration ghosts; return their positions (K, 3)."""
        model = robot.collision_model if geometry == "collision" else robot.visual_model
        poser = _Poser(robot, model)
        ghosts = []
        if start is not None:
            ghosts.append(("start", robot.as_configuration(start, "start"), START_RGBA))
        if markers.q is not None:
            ghosts.append(("goal", robot.as_configuration(markers.q, "goal"), GOAL_RGBA))
        for k, q in enumerate(markers.configurations):
            q = robot.as_configuration(q, f"goal configuration {k}")
            ghosts.append((f"goal_{k}", q, FAMILY_RGBA))
        for label, q in labelled:
            q = robot.as_configuration(q, f"goal configuration of family {label}")
            ghosts.append((f"family_{_node_name(label)}", q, FAMILY_RGBA))
        points = [np.zeros((0, 3))]
        for label, q, rgba in ghosts:
            poses = poser.poses(q)
            for g, n, T in zip(poser.objects, poser.names, poses, strict=True):
                obj = geometry_object(g, rgba)
                if obj is not None:
                    self.root["ghosts"][label][n].set_object(obj)
                    self.root["ghosts"][label][n].set_transform(T)
            points.append(np.array([T[:3, 3] for T in poses]))
        return np.concatenate(points)

    def _draw_constraints(
        self, robot: Robot, constraints: Sequence[Any], q: np.ndarray
    ) -> list[tuple[str, ConstraintMarker]]:
        """Draw the frames constraints act on at `q`; return (node, marker) to animate."""
        frames = []
        for i, c in enumerate(constraints):
            for j, m in enumerate(constraint_markers(c, robot)):
                frames.append((f"c{i}_{j}_{m.frame}", m))
        for name, m in frames:
            node = self.root["constraints"][name]
            node["triad"].set_object(mg.triad(0.1))
            if m.axis is not None:
                line = np.stack([-0.25 * m.axis, 0.25 * m.axis]).T.astype(np.float32)
                material = mg.LineBasicMaterial(color=_rgb_int(AXIS_RGBA))
                node["axis"].set_object(mg.Line(mg.PointsGeometry(line), material))
            node.set_transform(Kinematics(robot).frame_pose(q, m.frame))
        return frames

    def _draw_trace(self, robot: Robot, tip_frame: str) -> np.ndarray:
        """Draw the tip frame's path (about every 0.01 rad of joint motion); return it (M, 3)."""
        assert self.path is not None
        count = max(2, int(math.ceil(_path_length(robot, self.path) / 0.01)) + 1)
        tip = robot.frame_id(tip_frame)
        qs = _sample_path(robot, self.path, count)
        kin = Kinematics(robot)
        trace = np.array([kin.frame_pose(q, tip)[:3, 3] for q in qs])
        tube = _tube(trace, 0.004)
        if tube is not None:
            self.root["trace"].set_object(_Object(tube, _material(TRACE_RGBA)))
        return trace

    def _animate(
        self, visual: _Poser, frames: list[tuple[str, ConstraintMarker]], duration: float | None
    ) -> None:
        """Key frames of the robot and constraint frames along the path, at constant joint speed."""
        assert self.robot is not None and self.path is not None
        robot = self.robot
        if duration is None:  # about 1 rad/s of joint motion
            duration = float(np.clip(_path_length(robot, self.path) / 1.0, 2.0, 20.0))
        if not (np.isfinite(duration) and duration > 0):
            raise InvalidValue("duration", f"must be a positive number of seconds, got {duration}")
        qs = _sample_path(robot, self.path, max(2, int(round(duration * FPS)) + 1))
        kin = visual.kin
        anim = Animation(default_framerate=FPS)
        for k, q in enumerate(qs):
            with anim.at_frame(self.vis, k) as frame:
                for name, T in zip(visual.names, visual.poses(q), strict=True):
                    frame[f"{ROOT}/robot/{name}"].set_transform(T)
                for name, m in frames:
                    frame[f"{ROOT}/constraints/{name}"].set_transform(kin.frame_pose(q, m.frame))
        self.vis.set_animation(anim, play=True, repetitions=1)
        self.duration = (len(qs) - 1) / FPS
        self.frames = qs

    def _frame_view(
        self, points: np.ndarray, camera: Sequence[float] | None, target: Sequence[float] | None
    ) -> None:
        """Aim the camera: given values win, else frame `points` (K, 3) from `VIEW_DIRECTION`."""
        auto_camera, auto_target = _default_view(points)
        self.target = np.asarray(target if target is not None else auto_target, dtype=float)
        if camera is None:
            camera = self.target + (auto_camera - auto_target)
        self.set_camera(camera, self.target)

    def configuration_at(self, t: float) -> np.ndarray:
        """The robot's configuration (dof,) at animation time `t` [s], clamped to the animation."""
        if len(self.frames) == 0:
            raise InvalidValue("viewer", "has no animation")
        return self.frames[int(np.clip(round(t * FPS), 0, len(self.frames) - 1))].copy()

    def display(self, q: np.ndarray) -> None:
        """Place the robot at `q` (dof,); a playing animation takes over again."""
        if self.robot is None:
            raise InvalidValue("viewer", "has no robot drawn")
        visual = _Poser(self.robot, self.robot.visual_model)
        q = self.robot.as_configuration(q, "configuration")
        for n, T in zip(visual.names, visual.poses(q), strict=True):
            self.root["robot"][n].set_transform(T)

    def set_camera(self, camera: Sequence[float], target: Sequence[float] | None = None) -> None:
        """Move the camera to `camera` [m] (world); the page script aims it at `target`."""
        self.camera = np.asarray(camera, dtype=float).reshape(3)
        if target is not None:
            self.target = np.asarray(target, dtype=float).reshape(3)
        x, y, z = (float(v) for v in self.camera)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    # -- output --

    def static_html(self) -> str:
        """The scene as one self-contained HTML page (the viewer's JavaScript inlined)."""
        page, commands = _inline_commands(self.vis.static_html())
        page = inject_page_script(page, {"target": self.target.tolist(), "commands": commands})
        title = f"{self.name} - planner" if self.name else "planner"
        return page.replace("<title>MeshCat</title>", f"<title>{_escape(title)}</title>", 1)

    def save_html(self, path: str | os.PathLike) -> None:
        """Write `static_html()` to `path` (creating folders)."""
        path = os.fspath(path)
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.static_html())

    def open(self) -> Viewer:
        """Open the live page in the default web browser."""
        import webbrowser

        webbrowser.open(self.url, new=2)
        return self

    def close(self) -> None:
        """Stop the server."""
        self.vis.window.close()
        self.server.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _repr_html_(self) -> str:
        url = _escape(self.url)
        return (
            '<div style="height: 480px; width: 100%; resize: both; overflow: hidden">'
            f'<iframe src="{url}" style="width: 100%; height: 100%; border: none"></iframe>'
            "</div>"
        )

    def __repr__(self) -> str:
        what = f"{self.robot.name}, " if self.robot is not None else ""
        return f"Viewer({what}{self.server.web_url!r}, duration={self.duration:.2f} s)"


def _escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


def _obstacle_corners(o: Obstacle) -> np.ndarray:
    """World points bounding an obstacle (K, 3), for framing the view."""
    s = o.shape
    if isinstance(s, Box):
        half = np.asarray(s.size) / 2
    elif isinstance(s, Sphere):
        half = np.full(3, s.radius)
    elif isinstance(s, Cylinder):
        half = np.array([s.radius, s.radius, s.length / 2])
    else:
        half = np.zeros(3)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    return corners @ o.pose[:3, :3].T + o.pose[:3, 3]


# -- entry points -----------------------------------------------------------------------


def show(
    robot: Robot,
    world_or_scene: Any = None,
    result: Any = None,
    *,
    start: np.ndarray | None = None,
    goal: Any = None,
    constraints: Sequence[Any] | None = None,
    duration: float | None = None,
    tip_frame: str | None = None,
    ghosts: Literal["collision", "visual"] = "collision",
    camera: Sequence[float] | None = None,
    target: Sequence[float] | None = None,
    host: str = DEFAULT_HOST,
    port: int | None = None,
    print_url: bool = True,
) -> Viewer:
    """Show a robot in its world, playing `result`'s path, on a live meshcat server.

    Args:
        robot: the robot.
        world_or_scene: a `World`, or a `Problem` or `SceneSpec` (which also give the
            start, goal and constraints), or None for no obstacles.
        result: a `PlanResult`, a `planner plan --json` mapping, a path (N, dof), or None;
            goal configurations it reports are drawn as ghosts too.
        start: start configuration (dof,) (default: the problem's, else the path's first).
        goal: a goal (see the module docstring), default the problem's, else the path's last.
        constraints: constraints to draw (default: the problem's).
        duration: [s] playback time (default: about 1 rad/s of joint motion, 2-20 s).
        tip_frame: the frame whose trace is drawn (default: the robot's tip frame).
        ghosts: geometry of the ghosts: "collision" (light) or "visual" (as the robot).
        camera: [m] world camera position (default: framing the scene).
        target: [m] world point the camera looks at (default: the scene's centre).
        host: address the web server listens on; anything but loopback warns.
        port: web server port (default: the first free one from 7000).
        print_url: print the page's address.

    Returns:
        The `Viewer`; `viewer.url` is the page, `viewer.close()` stops the server.
    """
    world, start, goal, constraints, name = _unpack(world_or_scene, start, goal, constraints)
    if not is_loopback(host):
        warnings.warn(
            f"the meshcat viewer listens on {host}: anyone who can reach this "
            "machine there can watch the scene",
            stacklevel=2,
        )
    path = path_from_result(result, robot)
    server = MeshcatServer(host, port)
    try:
        viewer = Viewer(server)
        viewer.draw(
            robot,
            world,
            path=path,
            start=start,
            goal=goal,
            constraints=constraints,
            goal_configurations=result_goal_configurations(result),
            duration=duration,
            tip_frame=tip_frame,
            ghosts=ghosts,
            camera=camera,
            target=target,
            name=name,
        )
    except BaseException:
        server.close()
        raise
    if print_url:
        print(f"meshcat viewer: {viewer.url}", flush=True)
    return viewer


def _unpack(
    world_or_scene: Any, start: Any, goal: Any, constraints: Any
) -> tuple[World, Any, Any, list[Any], str]:
    """World, start, goal, constraints and name from `show`'s arguments."""
    from planner.io.scene import SceneSpec
    from planner.planning.problem import Problem

    name = ""
    if isinstance(world_or_scene, SceneSpec):
        world_or_scene = world_or_scene.problem
    if isinstance(world_or_scene, Problem):
        p = world_or_scene
        start = p.start if start is None else start
        goal = p.goal if goal is None else goal
        constraints = p.constraints if constraints is None else constraints
        world, name = p.world, p.name
    elif isinstance(world_or_scene, World):
        world = world_or_scene
    elif world_or_scene is None:
        world = World()
    else:
        raise InvalidValue(
            "world_or_scene",
            f"expected a World, Problem or SceneSpec, got {type(world_or_scene).__name__}",
        )
    return world, start, goal, list(constraints or ()), name


def save_html(problem: Problem, result: Any, path: str | os.PathLike) -> None:
    """Write one self-contained HTML page that plays `result`'s path in `problem`'s world.

    The page needs no network: meshcat's viewer JavaScript and every mesh are inlined.
    """
    with show(problem.robot, problem, result, print_url=False) as viewer:
        viewer.save_html(path)


# -- rendering saved pages ------------------------------------------------------------

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
    "--enable-logging=stderr",
    "--v=0",
)


def find_chromium() -> str | None:
    """The headless browser used by `screenshot`: $PLANNER_CHROMIUM, else chromium on PATH."""
    import shutil

    for name in (
        os.environ.get("PLANNER_CHROMIUM"),
        "chromium",
        "chromium-browser",
        "google-chrome",
    ):
        if name and (found := shutil.which(name)):
            return found
    return None


def screenshot(
    page: str | os.PathLike,
    png: str | os.PathLike,
    *,
    t: float | None = None,
    hide: Sequence[str] = (),
    size: tuple[int, int] = (1280, 800),
    browser: str | None = None,
    timeout: float = 180.0,
) -> str:
    """Render a saved page to a PNG in headless Chromium, paused at `t` [s]; return its log.

    Raises `PlannerError` unless the page ran all its scene commands without an error
    (Chromium itself exits 0 even when a page fails).
    """
    browser = browser or find_chromium()
    if browser is None:
        raise PlannerError("no Chromium found (install Debian's chromium, or set PLANNER_CHROMIUM)")
    for name in hide:
        if name not in GROUPS:
            raise InvalidValue("hide", f"unknown group '{name}'; known: {', '.join(GROUPS)}")
    page, png = os.path.abspath(os.fspath(page)), os.path.abspath(os.fspath(png))
    options = ([f"t={t:g}"] if t is not None else []) + ([f"hide={','.join(hide)}"] if hide else [])
    url = pathlib.Path(page).as_uri() + ("#" + "&".join(options) if options else "")
    if os.path.exists(png):
        os.remove(png)
    with tempfile.TemporaryDirectory(prefix="planner-chromium-") as profile:
        cmd = [
            browser,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            "--virtual-time-budget=2000",
            f"--screenshot={png}",
            url,
        ]
        try:
            done = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
            )
        except subprocess.TimeoutExpired:
            raise PlannerError(f"Chromium did not render {page} in {timeout:g} s") from None
    log = done.stdout + done.stderr
    ready = [line for line in log.splitlines() if "planner-viz: ready" in line]
    if not ready or " 0 failed" not in ready[-1] or not os.path.isfile(png):
        tail = [line for line in log.splitlines() if "CONSOLE" in line or "ERROR" in line][-5:]
        raise PlannerError(f"Chromium did not render {page}: " + (" | ".join(tail) or log[-500:]))
    return log


# -- batch results ----------------------------------------------------------------------


@dataclass(frozen=True)
class StoredRun:
    """One run read back from a results database (`planner bench`): its problem and path."""

    run_id: int
    problem_set: str  # experiments.name
    problem_id: str  # runs.problem_id, unique within the problem set
    planner: str = ""  # plannerConfigs.name
    outcome: str = ""  # runDetails.outcome
    joint_names: tuple[str, ...] | None = None
    path: np.ndarray | None = None  # (N, dof); None if the run returned no path


# What `read_run` reads: runs(id, problem_id, experimentid, plannerid),
# experiments(id, name), plannerConfigs(id, name), runDetails(runid, outcome, joint_names,
# path) with the joint names and the path as JSON; `problem_of_run` also reads the spec
# from benchMeta(key, value) (keys spec_text, spec_path).
_RUN_QUERY = """
SELECT r.id, r.problem_id, e.name, p.name, d.outcome, d.joint_names, d.path
FROM runs r LEFT JOIN experiments e ON r.experimentid = e.id
LEFT JOIN plannerConfigs p ON r.plannerid = p.id
LEFT JOIN runDetails d ON d.runid = r.id
WHERE r.id = ?
"""


def _connect(db_path: str) -> sqlite3.Connection:
    if not os.path.isfile(db_path):
        raise ResultsDatabaseError(db_path, "file not found")
    return sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)


def read_run(db_path: str | os.PathLike, run_id: int) -> StoredRun:
    """Read run `run_id` of a results database written by `planner bench`."""
    db_path = os.fspath(db_path)
    con = _connect(db_path)
    try:
        row = con.execute(_RUN_QUERY, (int(run_id),)).fetchone()
        if row is None:
            count, lo, hi = con.execute("SELECT COUNT(*), MIN(id), MAX(id) FROM runs").fetchone()
            raise RunNotFound(db_path, int(run_id), count, lo, hi)
    except sqlite3.DatabaseError as e:
        raise ResultsDatabaseError(db_path, f"not a planner results database ({e})") from None
    finally:
        con.close()
    rid, problem_id, problem_set, planner, outcome, names, path = row
    where = f"{db_path}: run {rid}"
    names = _json_column(names, f"{where}: joint names")
    path = _json_column(path, f"{where}: path")
    return StoredRun(
        run_id=int(rid),
        problem_set=str(problem_set or ""),
        problem_id=str(problem_id or ""),
        planner=str(planner or ""),
        outcome=str(outcome or ""),
        joint_names=tuple(str(n) for n in names) if names else None,
        path=np.array(path, dtype=float) if path else None,
    )


def _json_column(value: Any, where: str) -> Any:
    if value is None or value == "":
        return None
    try:
        return json.loads(value)
    except (TypeError, ValueError) as e:
        raise InvalidValue(where, f"not JSON ({e})") from None


def problem_of_run(db_path: str | os.PathLike, run: StoredRun) -> Problem:
    """The problem a stored run planned for.

    Rebuilt from the experiment spec kept in the database (`benchMeta`): its problem
    sources are expanded as `planner bench` expanded them and the run's problem set and
    problem id looked up. A database without a spec may name a native scene file as the
    problem id (absolute, or relative to the database's folder).
    """
    db_path = os.fspath(db_path)
    con = _connect(db_path)
    try:
        meta = dict(con.execute("SELECT key, value FROM benchMeta"))
    except sqlite3.DatabaseError:
        meta = {}
    finally:
        con.close()
    if "spec_text" not in meta:
        scene = run.problem_id
        if scene and not os.path.isabs(scene):
            scene = os.path.join(os.path.dirname(os.path.abspath(db_path)), scene)
        if not os.path.isfile(scene):
            raise ResultsDatabaseError(
                db_path,
                f"run {run.run_id}: no experiment spec (benchMeta) "
                f"and problem '{run.problem_id}' is not a scene file",
            )
        from planner.io.scene import load_scene

        return load_scene(scene).problem
    import yaml

    from planner.bench import expand_sources
    from planner.bench.problems import ProblemLoader
    from planner.bench.spec import spec_from_mapping

    spec = spec_from_mapping(yaml.safe_load(meta["spec_text"]), meta.get("spec_path", db_path))
    for problem_set in expand_sources(spec):
        if problem_set.name != run.problem_set:
            continue
        for ref in problem_set.problems:
            if ref.problem_id == run.problem_id:
                return ProblemLoader(cache_size=1).problem(ref, spec.goal)
    raise ResultsDatabaseError(
        db_path,
        f"run {run.run_id}: problem '{run.problem_id}' of set "
        f"'{run.problem_set}' is not in the stored spec's problems",
    )


if __name__ == "__main__" and "--serve" in sys.argv[1:]:
    raise SystemExit(_serve(sys.argv[1:]))
