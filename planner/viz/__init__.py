"""Meshcat playback: a robot, its world and a planned path, in a live viewer or one HTML file.

`show` draws a scene on a loopback-only meshcat server and returns the `Viewer`;
`save_html` writes one self-contained page; `screenshot` renders a saved page in
headless Chromium (docs/viewer.md). Modules, one idea each:

- `planner.viz.viewer`: the `Viewer` (scene groups, animation, camera), `show`, `save_html`;
- `planner.viz.meshes`: robot geometry and obstacle shapes as meshcat objects;
- `planner.viz.markers`: what goals and constraints ask to be drawn, the tip frame's trace;
- `planner.viz.results`: paths and goal configurations read from results;
- `planner.viz.page`: the page-options script and saved pages;
- `planner.viz.server`: the meshcat server subprocess, listening on one address only;
- `planner.viz.screenshot`: saved pages rendered in headless Chromium.

Only this package imports meshcat (through `planner.viz._meshcat`).
"""

from planner.viz.markers import ConstraintMarker, GoalMarkers, constraint_markers, goal_markers
from planner.viz.meshes import geometry_object, obstacle_object
from planner.viz.results import load_result_file, path_from_result, result_goal_configurations
from planner.viz.screenshot import find_chromium, screenshot
from planner.viz.server import DEFAULT_HOST, MeshcatServer, is_loopback
from planner.viz.viewer import Viewer, save_html, show

__all__ = [
    "DEFAULT_HOST",
    "ConstraintMarker",
    "GoalMarkers",
    "MeshcatServer",
    "Viewer",
    "constraint_markers",
    "find_chromium",
    "geometry_object",
    "goal_markers",
    "is_loopback",
    "load_result_file",
    "obstacle_object",
    "path_from_result",
    "result_goal_configurations",
    "save_html",
    "screenshot",
    "show",
]
