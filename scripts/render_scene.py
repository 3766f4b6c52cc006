"""Usage: python scripts/render_scene.py [--out docs/img/scene_endoscope.png] [--camera endoscope]

Render a still of the peg-transfer scene: the start pose, or mid-task (front ring lifted) with
--lifted, from a named camera (endoscope, endoscope_left, endoscope_right, overview).
"""

from __future__ import annotations

import sys

from telescale.errors import TelescaleError
from telescale.tools.cli import Parser, check_outputs, fail, positive_int


def run(args) -> str:
    """Render and write the PNG atomically; return its path."""
    import imageio.v3 as iio

    from telescale.render import ensure_gl, render_still

    check_outputs(out=args.out)
    ensure_gl()  # before telescale.world imports mujoco
    from telescale.tools.scripted import Script, pick
    from telescale.world import World

    w = World()
    if args.camera not in {w.model.camera(i).name for i in range(w.model.ncam)}:
        fail(
            f"--camera {args.camera!r} is invalid: expected endoscope, endoscope_left, endoscope_right or overview"
        )
    if args.lifted:
        s = Script(w)
        pick(s, "left", "ring_front")
    img = render_still(w, args.camera, args.width, args.height)
    from telescale.io import atomic_path

    with atomic_path(args.out, ".png") as tmp:
        iio.imwrite(tmp, img)
    return args.out


def main(argv: list[str] | None = None) -> int:
    """Parse, render, print the path."""
    p = Parser(description="Render a still of the scene.")
    p.add_argument("--out", default="docs/img/scene_endoscope.png", help="PNG file")
    p.add_argument("--camera", default="endoscope", help="camera name")
    p.add_argument("--width", type=positive_int, default=1280)
    p.add_argument("--height", type=positive_int, default=720)
    p.add_argument("--lifted", action="store_true", help="lift the front ring first")
    args = p.parse_args(argv)
    try:
        print(run(args))
    except TelescaleError as e:
        fail(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
