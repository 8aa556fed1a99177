"""Render a planned motion to a PNG: plan a scene, save its playback page, shoot it in Chromium.

Makes the README's picture; needs Debian's chromium (or $PLANNER_CHROMIUM).

    python scripts/viz_screenshot.py --scene scenes/panda_shelf.yaml --out docs/img/panda_shelf.png
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner import viz  # noqa: E402
from planner.io.scene import load_scene, plan_settings  # noqa: E402
from planner.planning import plan  # noqa: E402


def size(text: str) -> tuple[int, int]:
    w, _, h = text.partition("x")
    return int(w), int(h)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="scenes/panda_shelf.yaml", help="native scene YAML")
    ap.add_argument("--out", default="docs/img/panda_shelf.png", help="PNG to write")
    ap.add_argument("--at", type=float, default=0.55, help="animation time, as a fraction of it")
    ap.add_argument("--size", type=size, default=(1280, 800), help="WxH pixels")
    ap.add_argument("--seed", type=int, default=0, help="planner seed (default: the scene's)")
    args = ap.parse_args()

    spec = load_scene(args.scene)
    result = plan(spec.problem, plan_settings(spec, seed=args.seed))
    if not result.solved:
        print(f"no path: {result.message}", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        page = os.path.join(tmp, "page.html")
        with viz.show(spec.robot, spec, result, print_url=False) as viewer:
            viewer.save_html(page)
            t = args.at * viewer.duration
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        viz.screenshot(page, args.out, t=t, size=args.size)
    print(f"wrote {args.out} (t = {t:.2f} s of {viewer.duration:.2f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
