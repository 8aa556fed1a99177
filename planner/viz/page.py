"""The viewer's HTML page: the page-options script, saved pages with their commands inlined.

The same script runs in the live page (`planner.viz.server` serves it) and in saved pages.
It reads options from the URL fragment: ``#t=1.5`` pauses the animation at 1.5 s,
``#hide=ghosts,trace`` hides groups, ``#target=x,y,z`` and ``#camera=x,y,z`` set the
view (world coordinates [m]). It sets ``window.plannerViz`` (commands run, failed) and
logs "planner-viz: ready" once a saved page has run all its commands.

A saved page holds each mesh once (`share_payloads`): the same mesh recurs in the scene
(a robot's left and right arms, the ghosts at the start, the goal and every goal
configuration), and meshcat sends it whole with every object that shows it.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from planner.errors import PlannerError
from planner.viz._meshcat import umsgpack

ROOT = "planner"  # scene-tree group of everything drawn, under /meshcat
GROUPS = ("robot", "obstacles", "ghosts", "trace", "goal", "constraints")  # under ROOT

_VIEWER_STATEMENT = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'

SHARED_MIN_BYTES = 4096  # a mesh payload this large is written into a saved page once
PAYLOAD = "planner_payload"  # command type that defines a payload: {type, key, value | element}
SHARED = "planner_shared"  # {SHARED: key} in a command stands for the payload `key`
_SET_OBJECT = umsgpack.packb("set_object")  # as a command's type is packed, at its start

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
  // Payloads a saved page writes once (`share_payloads`): a command defines one, the
  // commands that use it hold {planner_shared: key} where meshcat expects the value.
  const payloads = {};
  function resolve(x) {
    if (x === null || typeof x !== "object" || ArrayBuffer.isView(x)) return x;
    const keys = Object.keys(x);
    if (keys.length === 1 && keys[0] === "%SHARED%") return payloads[x["%SHARED%"]];
    for (const k of keys) x[k] = resolve(x[k]);
    return x;
  }
  const run = viewer.handle_command.bind(viewer);
  viewer.handle_command = function (cmd) {
    if (cmd.type !== "%PAYLOAD%") return run(resolve(cmd));
    payloads[cmd.key] = cmd.element ? document.getElementById(cmd.element).textContent : cmd.value;
  };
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
    Each mesh is written once (`share_payloads`).
    """
    blobs = [base64.b64decode(m.group(1)) for m in _FETCH_COMMAND.finditer(page)]
    if not blobs:
        if 'fetch("data:' in page:
            raise PlannerError("the meshcat page has an unexpected layout (meshcat version?)")
        return page, 0
    groups, texts = share_payloads(blobs)
    calls = iter(
        "\n".join(f'plannerCommand("{base64.b64encode(c).decode("ascii")}");' for c in group)
        for group in groups
    )
    page = _FETCH_COMMAND.sub(lambda m: next(calls), page)
    if texts:
        if "<body>" not in page:
            raise PlannerError("the meshcat page has an unexpected layout (no <body>)")
        elements = "".join(
            f'<script type="text/plain" id="{key}">{text}</script>\n' for key, text in texts.items()
        )
        page = page.replace("<body>", "<body>\n" + elements, 1)
    return page, sum(len(g) for g in groups)


def _large(value: Any) -> bool:
    """True for a mesh-sized payload: a string, bytes or a packed array of SHARED_MIN_BYTES."""
    if isinstance(value, str | bytes):
        return len(value) >= SHARED_MIN_BYTES
    return isinstance(value, umsgpack.Ext) and len(value.data) >= SHARED_MIN_BYTES


def _digest(value: str | bytes | umsgpack.Ext) -> str:
    """A key naming a payload by its content (and its kind: text, bytes, array type)."""
    if isinstance(value, str):
        kind, data = b"s", value.encode("utf-8")
    elif isinstance(value, bytes):
        kind, data = b"b", value
    else:
        kind, data = b"x%d" % value.type, value.data
    return "p" + hashlib.sha256(kind + b":" + data).hexdigest()[:24]


def _leaves(node: Any, found: list[tuple[Any, Any]]) -> None:
    """(container, key) of every large payload in a decoded command, depth first."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        if _large(v):
            found.append((node, k))
        elif isinstance(v, dict | list):
            _leaves(v, found)


def _embeddable(text: str) -> bool:
    """True if `text` can sit raw in a `<script type="text/plain">` element."""
    lower = text.lower()
    return not any(s in lower for s in ("</script", "<script", "<!--"))


def share_payloads(commands: Sequence[bytes]) -> tuple[list[list[bytes]], dict[str, str]]:
    """Meshcat commands (msgpack) with every mesh payload written once.

    A payload of at least `SHARED_MIN_BYTES` (a mesh file's text or bytes, a geometry's
    arrays) that recurs is defined once, by a `PAYLOAD` command just before its first
    use; the commands that use it hold `{SHARED: key}` in its place. Text payloads
    (Collada, OBJ) are written raw into elements of the page instead of base64, which is
    a third larger, whether they recur or not.

    Returns one group of commands per given command (its payload definitions, then the
    command) and the texts to embed, by element id.
    """
    decoded: list[Any] = []
    uses: dict[str, int] = {}
    for raw in commands:
        found: list[tuple[Any, Any]] = []
        # only objects carry meshes (an animation is large too, but of small values)
        mesh_sized = len(raw) >= SHARED_MIN_BYTES and _SET_OBJECT in raw[:64]
        command = umsgpack.unpackb(raw) if mesh_sized else None
        if command is not None:
            _leaves(command, found)
        decoded.append((command, found))
        for node, k in found:
            key = _digest(node[k])
            uses[key] = uses.get(key, 0) + 1
    groups: list[list[bytes]] = []
    texts: dict[str, str] = {}
    defined: set[str] = set()
    for raw, (command, found) in zip(commands, decoded, strict=True):
        group: list[bytes] = []
        changed = False
        for node, k in found:
            value = node[k]
            key = _digest(value)
            text = isinstance(value, str) and _embeddable(value)
            if uses[key] < 2 and not text:
                continue
            if key not in defined:
                definition: dict[str, Any] = {"type": PAYLOAD, "key": key}
                if text:
                    definition["element"] = f"planner-{key}"
                    texts[definition["element"]] = value
                else:
                    definition["value"] = value
                group.append(umsgpack.packb(definition))
                defined.add(key)
            node[k] = {SHARED: key}
            changed = True
        group.append(umsgpack.packb(command) if changed else raw)
        groups.append(group)
    return groups, texts


def inject_page_script(page: str, defaults: Mapping[str, Any]) -> str:
    """Add the page-options script right after meshcat creates its viewer in `page`.

    `defaults` may hold `target` ([x, y, z] world) and `commands` (how many commands
    the page holds; the page logs "planner-viz: ready" once it has run them all).
    """
    if _VIEWER_STATEMENT not in page:
        raise PlannerError("the meshcat page has an unexpected layout (meshcat version?)")
    script = _PAGE_SCRIPT.replace("%ROOT%", ROOT).replace("%SHARED%", SHARED)
    script = script.replace("%PAYLOAD%", PAYLOAD)
    script = script.replace("%DEFAULTS%", json.dumps(dict(defaults)))
    return page.replace(_VIEWER_STATEMENT, _VIEWER_STATEMENT + script, 1)


def static_page(page: str, *, target: Iterable[float], name: str = "") -> str:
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
    "PAYLOAD",
    "ROOT",
    "SHARED",
    "SHARED_MIN_BYTES",
    "add_velocity_panel",
    "embed_html",
    "escape_html",
    "inject_page_script",
    "inline_commands",
    "share_payloads",
    "static_page",
    "write_page",
]
