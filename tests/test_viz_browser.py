"""Playback pages in headless Chromium.

A saved page: the robot and the obstacles are drawn where the camera sees them, and a later
animation time shows the robot moved. Regions are computed here, independently of
`planner.viz`: the robot's collision meshes (which wrap its visual meshes) and the
obstacles' faces, posed by Pinocchio and projected through the camera the page was given
(three.js' perspective, 75 deg vertical).

The live page: it gets the scene over its websocket, and its robot stands where Pinocchio
puts it at the time its URL asks for (read from the page's three.js scene over DevTools).
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import subprocess
import time
import urllib.request

import numpy as np
import pinocchio as pin
import pytest
from PIL import Image, ImageDraw

from planner import viz
from planner.io.scene import load_scene
from planner.viz.screenshot import CHROMIUM_FLAGS
from planner.viz.viewer import FPS
from planner.world.shapes import Box
from tests.conftest import SCENES, bounded
from tests.test_viz import page_commands

pytestmark = pytest.mark.skipif(viz.find_chromium() is None, reason="chromium is not installed")

SIZE = (1280, 800)
CAMERA = np.array([-0.55, -0.75, 1.08])  # [m] world
TARGET = np.array([0.35, 0.0, 0.41])  # [m] world
FOV = 75.0  # [deg] meshcat's default camera
EVERYTHING = ("robot", "obstacles", "ghosts", "trace", "goal", "constraints")


def project(points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (K, 2) of world points (K, 3), as three.js' camera draws them."""
    f = TARGET - CAMERA
    f /= np.linalg.norm(f)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = points - CAMERA
    x, y, z = d @ r, d @ u, d @ f
    t = np.tan(np.radians(FOV) / 2)
    w, h = SIZE
    return np.stack([(x / (z * t * w / h) + 1) / 2 * w, (1 - y / (z * t)) / 2 * h], axis=-1)


def mask(triangles: np.ndarray) -> np.ndarray:
    """Pixels covered by world triangles (M, 3, 3)."""
    img = Image.new("1", SIZE, 0)
    draw = ImageDraw.Draw(img)
    for tri in project(triangles.reshape(-1, 3)).reshape(-1, 3, 2):
        draw.polygon([tuple(p) for p in tri], fill=1)
    return np.asarray(img, dtype=bool)


def grow(m: np.ndarray, pixels: int) -> np.ndarray:
    out = m.copy()
    for _ in range(pixels):
        g = out.copy()
        g[1:] |= out[:-1]
        g[:-1] |= out[1:]
        g[:, 1:] |= out[:, :-1]
        g[:, :-1] |= out[:, 1:]
        out = g
    return out


def shrink(m: np.ndarray, pixels: int) -> np.ndarray:
    return ~grow(~m, pixels)


def box_triangles(size, pose: np.ndarray) -> np.ndarray:
    """World triangles (12, 3, 3) of a box of full side lengths `size` at `pose`."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    c = (corners * np.asarray(size) / 2) @ pose[:3, :3].T + pose[:3, 3]
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return np.array([t for a, b, e, d in faces for t in ([c[a], c[b], c[d]], [c[b], c[e], c[d]])])


def robot_triangles(robot, q: np.ndarray) -> np.ndarray:
    """World triangles of the robot's collision meshes at `q` (boxes and spheres left out)."""
    data, gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    pin.forwardKinematics(robot.model, data, robot.space.q_pin(q))
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata)
    out = []
    for i, g in enumerate(robot.collision_model.geometryObjects):
        geom = g.geometry
        if getattr(geom, "num_tris", 0) <= 0:
            continue
        T = gdata.oMg[i].homogeneous
        v = np.asarray(geom.vertices()) @ T[:3, :3].T + T[:3, 3]
        f = np.array([[geom.tri_indices(i)[k] for k in range(3)] for i in range(geom.num_tris)])
        out.append(v[f])
    return np.concatenate(out)


def differs(a: np.ndarray, b: np.ndarray, threshold: int = 30) -> np.ndarray:
    """Pixels whose colours differ by more than `threshold` (sum over RGB)."""
    return np.abs(a.astype(int) - b.astype(int)).sum(axis=-1) > threshold


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    from planner.io.scene import plan_settings
    from planner.planning import plan

    spec = load_scene(os.path.join(SCENES, "panda_shelf.yaml"))
    result = plan(spec.problem, bounded(plan_settings(spec)))
    assert result.solved
    folder = tmp_path_factory.mktemp("viz")
    page = folder / "page.html"
    with viz.show(spec.robot, spec, result, camera=CAMERA, target=TARGET) as viewer:
        viewer.save_html(page)
        t_late = 0.5 * viewer.duration
        q_late = viewer.configuration_at(t_late)
    shots = {}
    for name, t, hide in (
        ("start", 0.0, ()),
        ("late", t_late, ()),
        ("background", 0.0, EVERYTHING),
    ):
        png = folder / f"{name}.png"
        viz.screenshot(page, png, t=t, hide=hide, size=SIZE)
        shots[name] = np.asarray(Image.open(png).convert("RGB"))
    return spec, result, q_late, shots


def fraction(m: np.ndarray) -> float:
    return float(m.mean()) if m.size else 0.0


def test_screenshots_show_robot_obstacles_and_motion(renders):
    spec, result, q_late, shots = renders
    robot, world = spec.robot, spec.world
    start, late, bg = shots["start"], shots["late"], shots["background"]
    assert start.shape == late.shape == bg.shape == (SIZE[1], SIZE[0], 3)

    robot_start = mask(robot_triangles(robot, result.path[0]))
    robot_late = mask(robot_triangles(robot, q_late))
    ghosts = robot_start | mask(robot_triangles(robot, result.path[-1]))
    obstacles = {
        o.name: mask(box_triangles(o.shape.size, o.pose))
        for o in world.obstacles
        if isinstance(o.shape, Box)
    }
    assert len(obstacles) == len(world.obstacles) == 8
    drawn = robot_start | robot_late | ghosts | np.logical_or.reduce(list(obstacles.values()))

    # Where nothing is drawn the page shows its background (the trace runs near the robot,
    # meshcat's controls bar sits at the top).
    empty = ~grow(drawn, 12)
    empty[:30] = False
    assert empty.sum() > 300_000
    assert fraction(differs(start, bg)[empty]) < 0.01  # seen: 0.0

    # The robot at the start is drawn where it stands.
    inner = shrink(robot_start, 3)
    assert inner.sum() > 10_000  # seen: 27,500 pixels
    assert fraction(differs(start, bg)[inner]) > 0.95  # seen: 1.0

    # Every obstacle is drawn, in its colour (shading changes it a little).
    for o in world.obstacles:
        visible = shrink(obstacles[o.name], 3) & ~grow(robot_start | ghosts, 4)
        assert visible.sum() > 1_000, o.name  # seen: 3,700 (box) to 141,000 (table)
        assert fraction(differs(start, bg)[visible]) > 0.95, o.name  # seen: >= 0.9995
        colour = np.median(start[visible], axis=0)
        expected = 255 * np.asarray(o.color[:3])
        assert np.abs(colour - expected).max() < 30, (o.name, colour, expected)  # seen: <= 5

    # Later in the animation the robot is elsewhere: where it arrived (away from where it
    # started and from the ghosts) and where it left, the picture changed; elsewhere not.
    arrived = shrink(robot_late, 3) & ~grow(robot_start | ghosts, 4)
    left = shrink(robot_start, 3) & ~grow(robot_late, 4)
    still = ~grow(robot_start | robot_late, 8)
    assert arrived.sum() > 1_000 and left.sum() > 1_000  # seen: 3,904 and 5,407
    assert fraction(differs(late, start)[arrived]) > 0.8  # seen: 0.93
    assert fraction(differs(late, bg)[arrived]) > 0.8  # seen: 0.95
    assert fraction(differs(late, start)[left]) > 0.8  # seen: 0.94
    assert fraction(differs(late, start)[still]) < 0.005  # seen: 0.000003


class DevTools:
    """Headless Chromium driven over the DevTools protocol (tornado's websocket client)."""

    def __init__(self, folder):
        self.log = open(folder / "chromium.log", "w+")
        self.proc = subprocess.Popen(
            [
                viz.find_chromium(),
                *CHROMIUM_FLAGS,
                f"--user-data-dir={folder / 'profile'}",
                "--window-size=640,400",
                "--remote-debugging-port=0",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=self.log,
            stdin=subprocess.DEVNULL,
        )
        self.ids = 0

    async def connect(self, timeout: float = 30.0) -> None:
        from tornado.websocket import websocket_connect

        deadline = time.monotonic() + timeout
        while not (m := re.search(r"DevTools listening on ws://[^:]+:(\d+)/", self.text())):
            assert time.monotonic() < deadline, self.text()[-2000:]
            await asyncio.sleep(0.1)
        with urllib.request.urlopen(f"http://127.0.0.1:{m.group(1)}/json", timeout=10) as r:
            page = next(t for t in json.load(r) if t["type"] == "page")
        self.ws = await websocket_connect(page["webSocketDebuggerUrl"], max_message_size=1 << 26)

    def text(self) -> str:
        self.log.seek(0)
        return self.log.read()

    async def call(self, method: str, **params):
        self.ids += 1
        message = {"id": self.ids, "method": method, "params": params}
        await self.ws.write_message(json.dumps(message))
        while True:
            msg = json.loads(await self.ws.read_message())
            if msg.get("id") == self.ids:
                assert "error" not in msg, msg
                return msg["result"]

    async def evaluate(self, expression: str):
        r = await self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        assert "exceptionDetails" not in r, r
        return r["result"].get("value")

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait()
        self.log.close()


def test_live_page_gets_the_scene_over_its_websocket(tmp_path):
    # The live page (served by the loopback server) receives the scene over its websocket;
    # paused at t by its URL, its robot stands where forward kinematics puts it.
    spec = load_scene(os.path.join(SCENES, "panda_shelf.yaml"))
    path = np.array([spec.problem.start, spec.problem.goal.q])
    with viz.show(spec.robot, spec, path, duration=2.0, print_url=False) as viewer:
        expected = len(page_commands(viewer.static_html()))  # a live page shares no meshes
        k = 33  # a key frame: t = k / FPS
        q = viewer.configuration_at(k / FPS)
        url = f"{viewer.url}&t={k / FPS:.6f}"
        names = [g.name for g in spec.robot.visual_model.geometryObjects]
        state = asyncio.run(live_state(tmp_path, url, expected, names))
    assert state["commands"] == expected and state["failed"] == 0
    assert state["actions"] == len(names)
    assert state["time"] == pytest.approx(k / FPS)
    assert state["grid"] is False
    x, y, z = viewer.target
    np.testing.assert_allclose(state["target"], [x, z, -y], atol=1e-6)  # three.js is y-up
    data, gdata = spec.robot.model.createData(), pin.GeometryData(spec.robot.visual_model)
    pin.forwardKinematics(spec.robot.model, data, spec.robot.space.q_pin(q))
    pin.updateGeometryPlacements(spec.robot.model, data, spec.robot.visual_model, gdata)
    for i, name in enumerate(names):
        np.testing.assert_allclose(state["positions"][name], gdata.oMg[i].translation, atol=1e-5)


async def live_state(folder, url: str, expected: int, names: list[str]) -> dict:
    chrome = DevTools(folder)
    try:
        await chrome.connect()
        await chrome.call("Page.navigate", url=url)
        deadline = time.monotonic() + 300  # a guard against a hang: a loaded machine needs 60 s
        while (await chrome.evaluate("window.plannerViz ? plannerViz.commands : 0")) < expected:
            assert time.monotonic() < deadline, "the live page did not get the whole scene"
            await asyncio.sleep(0.25)
        await asyncio.sleep(0.5)
        return await chrome.evaluate(
            f"const names = {json.dumps(names)};"
            + """(() => {
            const find = (p) => viewer.scene_tree.find(p).object;
            const positions = {};
            for (const n of names) {
                const o = find(["meshcat", "planner", "robot", n]);
                positions[n] = [o.position.x, o.position.y, o.position.z];
            }
            const t = viewer.controls.target;
            return {commands: plannerViz.commands, failed: plannerViz.failed,
                    actions: viewer.animator.actions.length,
                    time: viewer.animator.actions[0].time, grid: find(["Grid"]).visible,
                    target: [t.x, t.y, t.z], positions};
        })()"""
        )
    finally:
        chrome.close()
