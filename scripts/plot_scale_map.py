"""Usage: python scripts/plot_scale_map.py [--out docs/img/scale_map.png] [--k 100] [--min-scale 0.5]

Draw the paper's Fig. 4: positional scaling's scale_s over a bird's-eye view of the peg board.
"""

from __future__ import annotations

import argparse
import sys

from telescale.errors import ConfigError
from telescale.plots import plot_scale_map
from telescale.tools.cli import Parser, fail, positive_float


def build_parser() -> Parser:
    """Command-line flags of this script."""
    p = Parser(description=__doc__.splitlines()[2])
    p.add_argument("--out", default="docs/img/scale_map.png", help="PNG file to write")
    p.add_argument("--k", type=positive_float, default=100.0, help="rate of scale change [1/m]")
    p.add_argument("--min-scale", type=positive_float, default=0.5, help="lower bound of scale_s")
    p.add_argument("--max-scale", type=positive_float, default=1.0, help="upper bound of scale_s")
    return p


def run(args: argparse.Namespace) -> str:
    """Write the figure and return its path."""
    return plot_scale_map(args.out, k=args.k, min_scale=args.min_scale, max_scale=args.max_scale)


def main(argv: list[str] | None = None) -> int:
    """Parse flags, draw, print the path."""
    args = build_parser().parse_args(argv)
    try:
        print(run(args))
    except ConfigError as e:
        fail(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
