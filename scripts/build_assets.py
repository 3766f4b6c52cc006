"""Usage: python scripts/build_assets.py [--root assets]

Regenerate the MJCF assets and meshes (PSM, peg board, scene) from telescale's geometry.
"""

from __future__ import annotations

import sys

from telescale.mjcf import build_all
from telescale.tools.cli import Parser


def main(argv: list[str] | None = None) -> int:
    """Write every asset and print the paths."""
    p = Parser(description="Regenerate assets/ from telescale's geometry.")
    p.add_argument("--root", default="assets", help="assets folder to write into")
    args = p.parse_args(argv)
    for path in build_all(args.root):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
