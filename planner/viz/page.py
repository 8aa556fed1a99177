"""The viewer's HTML page: the page-options script, saved pages with their commands inlined.

The same script runs in the live page (`planner.viz.server` serves it) and in saved pages.
It reads options from the URL fragment: ``#t=1.5`` pauses the animation at 1.5 s,
``#hide=ghosts,trace`` hides groups, ``#target=x,y,z`` and ``#camera=x,y,z`` set the
view (world coordinates [m]). It sets ``window.plannerViz`` (commands run, failed) and
logs "planner-viz: ready" once a saved page has run all its commands.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from typing import Any

from planner.errors import PlannerError

ROOT = "planner"  # scene-tree group of everything drawn, under /meshcat
GROUPS = ("robot", "obstacles", "ghosts", "trace", "goal", "constraints")  # under ROOT

_VIEWER_STATEMENT = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'

_PAGE_SCRIPT = """
(function (viewer, defaults) {
  // planner.viz page options from the URL fragment: #t=1.5&hide=ghosts,trace&target=x,y,z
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


def inline_commands(page: str) -> tuple[str, int]:
    """Make a saved page's `fetch()`-wrapped commands plain calls; return it and their count.

    Plain calls run in order while the page loads, so the page knows when it is complete.
    """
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


def static_page(page: str, *, target: Sequence[float], name: str = "") -> str:
    """A meshcat `static_html()` page made self-running: commands inlined, options, title.

    `target` [m] is the world point the camera looks at unless the URL says otherwise;
    `name` (the problem's) goes into the title.
    """
    page, commands = inline_commands(page)
    defaults = {"target": [float(v) for v in target], "commands": commands}
    page = inject_page_script(page, defaults)
    title = f"{name} - planner" if name else "planner"
    return page.replace("<title>MeshCat</title>", f"<title>{escape_html(title)}</title>", 1)


_VELOCITY_PANEL = """
<div id="planner-velocities" style="position: fixed; left: 8px; bottom: 8px; z-index: 10;
     background: rgba(255, 255, 255, 0.85); border: 1px solid #ccc; padding: 2px">%SVG%</div>
<script>
(function (duration) {
  // the cursor follows meshcat's animation time (seconds: the scrub bar's)
  const cursor = document.getElementById("planner-cursor");
  const rect = cursor.ownerSVGElement.querySelector("rect");
  const x0 = parseFloat(rect.getAttribute("x")), w = parseFloat(rect.getAttribute("width"));
  function tick() {
    const a = window.viewer && window.viewer.animator;
    const t = a ? Math.min(Math.max(a.time || 0, 0), duration) : 0;
    const x = x0 + (duration > 0 ? w * t / duration : 0);
    cursor.setAttribute("x1", x); cursor.setAttribute("x2", x);
    window.requestAnimationFrame(tick);
  }
  tick();
})(%DURATION%);
</script>
"""


def add_velocity_panel(page: str, svg: str, duration: float) -> str:
    """`page` with `svg` (a velocity plot with a `#planner-cursor` line) under the player.

    The cursor follows the animation time, which meshcat's scrub bar shows in seconds.
    """
    if "</body>" not in page:
        raise PlannerError("the meshcat page has an unexpected layout (no </body>)")
    panel = _VELOCITY_PANEL.replace("%SVG%", svg).replace("%DURATION%", json.dumps(float(duration)))
    head, tail = page.rsplit("</body>", 1)
    return head + panel + "</body>" + tail


def write_page(path: str | os.PathLike, page: str) -> None:
    """Write `page` to `path`, creating its folders."""
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(page)


def embed_html(url: str) -> str:
    """An HTML snippet showing the live page at `url` in a resizable frame (notebooks)."""
    return (
        '<div style="height: 480px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe src="{escape_html(url)}" style="width: 100%; height: 100%; border: none">'
        "</iframe></div>"
    )


def escape_html(s: str) -> str:
    """`s` with the characters HTML text and attribute values reserve escaped."""
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


__all__ = [
    "GROUPS",
    "ROOT",
    "add_velocity_panel",
    "embed_html",
    "escape_html",
    "inject_page_script",
    "inline_commands",
    "static_page",
    "write_page",
]
