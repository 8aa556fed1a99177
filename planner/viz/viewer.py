"""The viewer: a robot, its world and a planned path as one meshcat scene, live or saved.

What is drawn, as meshcat scene-tree groups under ``/meshcat/planner``:

- ``robot``: the robot's visual meshes and the bodies it carries, animated along the
  path (meshcat's play, pause and time scrubber are under *Animations* in the controls
  panel);
- ``obstacles``: the world's obstacles in their colours (octrees as their voxels);
- ``ghosts``: translucent copies of the robot at the start (green) and the goal
  (orange), and at the goal configurations a result reports (``family_<label>``, one
  per IK family);
- ``trace``: the path of the tip frame (a thin tube: WebGL draws lines 1 px wide);
- ``goal``: target frames of pose goals (triads) and Task Space Regions (boxes);
- ``constraints``: the frames constraints act on, riding along with the robot.

What goals and constraints offer to draw is read in `planner.viz.markers`, paths and
reported goal configurations in `planner.viz.results`.
"""

from __future__ import annotations

import math
import os
import warnings
import webbrowser
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from planner.errors import InvalidValue
from planner.io.scene import SceneSpec
from planner.kinematics.kinematics import Kinematics
from planner.model.robot import Robot
from planner.planning.problem import Problem
from planner.trajectory.trajectory import Trajectory
from planner.viz._meshcat import Animation
from planner.viz.markers import (
    ConstraintMarker,
    GoalMarkers,
    constraint_markers,
    constraint_objects,
    goal_markers,
    pose_object,
    region_object,
    trace_object,
    trace_points,
)
from planner.viz.meshes import geometry_object, obstacle_corners, obstacle_object
from planner.viz.page import ROOT, add_velocity_panel, embed_html, static_page, write_page
from planner.viz.plots import velocity_svg
from planner.viz.results import (
    TimedSamples,
    path_from_result,
    path_length,
    result_goal_configurations,
    sample_path,
    timed_samples,
)
from planner.viz.server import DEFAULT_HOST, MeshcatServer, is_loopback
from planner.world import World

FPS = 30  # animation key frames per second
TRAJECTORY_FPS = 100  # key frames per second of a timed trajectory (its time, to 10 ms)

START_RGBA = (0.2, 0.8, 0.3, 0.25)
GOAL_RGBA = (1.0, 0.55, 0.1, 0.25)
FAMILY_RGBA = (1.0, 0.8, 0.2, 0.2)

CAMERA_FOV = 75.0  # [deg] vertical field of view of meshcat's default camera
VIEW_DIRECTION = (-1.0, -0.5, 0.9)  # from the scene centre towards the camera


class _Poser:
    """World poses of a geometry model's objects for planning vectors, through `Kinematics`.

    The visual model has nothing of attached bodies: they are drawn from their collision
    geometry (`Robot.attached_geometry`), in their own colours.
    """

    def __init__(self, robot: Robot, model: Any):
        self.robot = robot
        self.kin = Kinematics(robot)
        self.objects = list(model.geometryObjects)
        if model is not robot.collision_model:
            cm = robot.collision_model.geometryObjects
            self.objects += [cm[i] for i in sorted(robot.attached_geometry)]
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
    """Node names for `names`, made unique by `_1`, `_2`, ... suffixes."""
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
        self.vis = server.visualizer()
        self.root = self.vis[ROOT]
        self.robot: Robot | None = None
        self.name = ""
        self.path: np.ndarray | None = None  # (N, dof) the path being played
        self.duration = 0.0  # [s] of the animation (0: no animation)
        self.frames = np.zeros((0, 0))  # (n, dof) key-frame configurations, 1/fps s apart
        self.fps = FPS  # key frames per second of the animation
        self.trajectory: TimedSamples | None = None  # played in real time when given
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
        trajectory: TimedSamples | None = None,
    ) -> None:
        """Draw everything, replacing what was drawn before; see `show` for the arguments.

        `goal_configurations` adds (label, q) ghosts to the goal's own (`show` passes the
        result's, see `result_goal_configurations`). A `trajectory` is played in real time
        (its own duration; `duration` is then ignored) and traced along its samples.
        """
        if ghosts not in ("collision", "visual"):
            raise InvalidValue("ghosts", f"expected 'collision' or 'visual', got {ghosts!r}")
        if trajectory is not None and path is None:
            path = trajectory.positions[[0, -1]]
        self._clear(robot, path, name)
        self.trajectory = None if trajectory is None else trajectory.in_order(robot)
        markers = goal_markers(goal)
        if self.path is not None:
            start = self.path[0] if start is None else start
            markers.q = self.path[-1] if markers.q is None else markers.q
        q_show = next((q for q in (start, markers.q) if q is not None), robot.space.neutral())
        q_show = robot.space.as_configuration(q_show, "start")

        visual = _Poser(robot, robot.visual_model)
        points = [self._draw_obstacles(world), self._draw_robot(visual, q_show)]
        points.append(self._draw_ghosts(robot, start, markers, goal_configurations, ghosts))
        points.append(self._draw_goal(markers))
        frames = self._draw_constraints(robot, constraints, q_show)
        if self.path is not None:
            points.append(self._draw_trace(robot, tip_frame or robot.tip_frame))
            self._animate(visual, frames, duration)
        self._frame_view(np.concatenate(points), camera, target)

    def _clear(self, robot: Robot, path: np.ndarray | None, name: str) -> None:
        """Delete what was drawn and the animation; take the new robot, path and name."""
        if self.duration:
            self.vis.set_animation(Animation(), play=False)  # drop the previous animation
        self.root.delete()
        self.vis["/Grid"].set_property("visible", False)  # the obstacles give the scale
        self.robot, self.name = robot, name
        self.duration, self.frames = 0.0, np.zeros((0, robot.dof))
        self.path = None if path is None or len(path) == 0 else np.asarray(path, dtype=float)

    def _draw_obstacles(self, world: World) -> np.ndarray:
        """Draw the obstacles; return points bounding them (K, 3)."""
        points = [np.zeros((1, 3))]
        for o in world.obstacles:
            node = self.root["obstacles"][_node_name(o.name)]
            node.set_object(obstacle_object(o))
            node.set_transform(o.pose)
            points.append(obstacle_corners(o))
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
        points = [np.zeros((0, 3))]
        for label, q, rgba in _ghosts(robot, start, markers, labelled):
            poses = poser.poses(q)
            for g, n, T in zip(poser.objects, poser.names, poses, strict=True):
                obj = geometry_object(g, rgba)
                if obj is not None:
                    self.root["ghosts"][label][n].set_object(obj)
                    self.root["ghosts"][label][n].set_transform(T)
            points.append(np.array([T[:3, 3] for T in poses]))
        return np.concatenate(points)

    def _draw_goal(self, markers: GoalMarkers) -> np.ndarray:
        """Draw target frames (triads) and regions (boxes); return the frames' origins (K, 3)."""
        for k, T in enumerate(markers.poses):
            self.root["goal"][f"pose_{k}"].set_object(pose_object())
            self.root["goal"][f"pose_{k}"].set_transform(T)
        for k, (T, size) in enumerate(markers.regions):
            self.root["goal"][f"region_{k}"].set_object(region_object(size))
            self.root["goal"][f"region_{k}"].set_transform(T)
        return np.array([T[:3, 3] for T in markers.poses]).reshape(-1, 3)

    def _draw_constraints(
        self, robot: Robot, constraints: Sequence[Any], q: np.ndarray
    ) -> list[tuple[str, ConstraintMarker]]:
        """Draw the frames constraints act on at `q`; return (node, marker) to animate."""
        frames = []
        for i, c in enumerate(constraints):
            for j, m in enumerate(constraint_markers(c, robot)):
                frames.append((f"c{i}_{j}_{m.frame}", m))
        kin = Kinematics(robot)
        for name, m in frames:
            node = self.root["constraints"][name]
            for part, obj in constraint_objects(m).items():
                node[part].set_object(obj)
            node.set_transform(kin.frame_pose(q, m.frame))
        return frames

    def _draw_trace(self, robot: Robot, tip_frame: str) -> np.ndarray:
        """Draw the tip frame's path (about every 0.01 rad of joint motion); return it (M, 3)."""
        assert self.path is not None
        played = self.path if self.trajectory is None else self.trajectory.positions
        trace = trace_points(robot, played, tip_frame)
        tube = trace_object(trace)
        if tube is not None:
            self.root["trace"].set_object(tube)
        return trace

    def _animate(
        self, visual: _Poser, frames: list[tuple[str, ConstraintMarker]], duration: float | None
    ) -> None:
        """Key frames of the robot and constraint frames along the path, at constant joint speed."""
        assert self.robot is not None and self.path is not None
        qs, fps = self._key_frames(duration)
        kin = visual.kin
        anim = Animation(default_framerate=fps)
        for k, q in enumerate(qs):
            with anim.at_frame(self.vis, k) as frame:
                for name, T in zip(visual.names, visual.poses(q), strict=True):
                    frame[f"{ROOT}/robot/{name}"].set_transform(T)
                for name, m in frames:
                    frame[f"{ROOT}/constraints/{name}"].set_transform(kin.frame_pose(q, m.frame))
        self.vis.set_animation(anim, play=True, repetitions=1)
        self.duration = (len(qs) - 1) / fps
        self.frames, self.fps = qs, fps

    def _key_frames(self, duration: float | None) -> tuple[np.ndarray, int]:
        """Key-frame configurations (n, dof) and their rate.

        A trajectory plays in real time; a path at constant joint speed over `duration`
        (default about 1 rad/s).
        """
        assert self.robot is not None and self.path is not None
        if self.trajectory is not None:
            n = max(1, int(np.ceil(self.trajectory.duration * TRAJECTORY_FPS - 1e-9)))
            t = np.minimum(np.arange(n + 1) / TRAJECTORY_FPS, self.trajectory.duration)
            return self.trajectory.positions_at(t), TRAJECTORY_FPS
        if duration is None:  # about 1 rad/s of joint motion
            duration = float(np.clip(path_length(self.robot, self.path) / 1.0, 2.0, 20.0))
        if not (np.isfinite(duration) and duration > 0):
            raise InvalidValue("duration", f"must be a positive number of seconds, got {duration}")
        return sample_path(self.robot, self.path, max(2, int(round(duration * FPS)) + 1)), FPS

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
        return self.frames[int(np.clip(round(t * self.fps), 0, len(self.frames) - 1))].copy()

    def display(self, q: np.ndarray) -> None:
        """Place the robot at `q` (dof,); a playing animation takes over again."""
        if self.robot is None:
            raise InvalidValue("viewer", "has no robot drawn")
        visual = _Poser(self.robot, self.robot.visual_model)
        q = self.robot.space.as_configuration(q, "configuration")
        for n, T in zip(visual.names, visual.poses(q), strict=True):
            self.root["robot"][n].set_transform(T)

    def set_camera(
        self,
        camera: Sequence[float] | np.ndarray,
        target: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Move the camera to `camera` [m] (world); the page script aims it at `target`."""
        self.camera = np.asarray(camera, dtype=float).reshape(3)
        if target is not None:
            self.target = np.asarray(target, dtype=float).reshape(3)
        x, y, z = (float(v) for v in self.camera)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    # -- output --

    def static_html(self) -> str:
        """The scene as one self-contained HTML page (the viewer's JavaScript inlined).

        With a trajectory, its joint velocities are plotted under the player, with a
        cursor that follows the animation's time.
        """
        page = static_page(self.vis.static_html(), target=self.target, name=self.name)
        if self.trajectory is not None:
            page = add_velocity_panel(page, velocity_svg(self.trajectory), self.trajectory.duration)
        return page

    def save_html(self, path: str | os.PathLike) -> None:
        """Write `static_html()` to `path` (creating folders)."""
        write_page(path, self.static_html())

    def open(self) -> Viewer:
        """Open the live page in the default web browser."""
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
        return embed_html(self.url)

    def __repr__(self) -> str:
        what = f"{self.robot.name}, " if self.robot is not None else ""
        return f"Viewer({what}{self.server.web_url!r}, duration={self.duration:.2f} s)"


def _ghosts(
    robot: Robot, start: Any, markers: GoalMarkers, labelled: Sequence[tuple[str, np.ndarray]]
) -> list[tuple[str, np.ndarray, tuple[float, ...]]]:
    """(node, q (dof,), rgba) of each ghost: start, goal, goal and result configurations."""
    ghosts: list[tuple[str, np.ndarray, tuple[float, ...]]] = []
    if start is not None:
        ghosts.append(("start", robot.space.as_configuration(start, "start"), START_RGBA))
    if markers.q is not None:
        ghosts.append(("goal", robot.space.as_configuration(markers.q, "goal"), GOAL_RGBA))
    for label, q in labelled:
        q = robot.space.as_configuration(q, f"goal configuration of family {label}")
        ghosts.append((f"family_{_node_name(label)}", q, FAMILY_RGBA))
    return ghosts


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
        result: a `PlanResult`, a `planner plan --json` mapping, a path (N, dof), a
            `Trajectory`, or None; goal configurations it reports are drawn as ghosts too.
            A result with a trajectory (`planner plan --trajectory`) plays it in real time.
        start: start configuration (dof,) (default: the problem's, else the path's first).
        goal: a goal (see `planner.viz.markers`), default the problem's, else the path's last.
        constraints: constraints to draw (default: the problem's).
        duration: [s] playback time of a path without a trajectory (default: about
            1 rad/s of joint motion, 2-20 s).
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
    path = None if isinstance(result, Trajectory) else path_from_result(result, robot)
    trajectory = timed_samples(result)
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
            trajectory=trajectory,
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


__all__ = ["FPS", "Viewer", "save_html", "show"]
