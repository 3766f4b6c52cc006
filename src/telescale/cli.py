"""``telescale``: the front door. ``telescale SUBCOMMAND --help`` for each one's flags.

Each subcommand is a module of :mod:`telescale.commands`, imported only when it runs, so
``telescale --help`` is quick and one command's dependencies do not slow another's start.
"""

from __future__ import annotations

import importlib
import sys

from telescale._version import __version__
from telescale.commands import COMMANDS

__all__ = ["main"]


def _usage() -> str:
    width = max(map(len, COMMANDS))
    rows = "\n".join(f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items())
    return (
        "usage: telescale SUBCOMMAND [flags]\n\n"
        "A MuJoCo testbed for motion scaling in surgical teleoperation under delay.\n\n"
        f"subcommands:\n{rows}\n\n"
        "telescale SUBCOMMAND --help shows a subcommand's flags; telescale --version the version."
    )


def main(argv: list[str] | None = None) -> int:
    """Dispatch to a subcommand; an unknown one is a one-line error with exit status 2."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0 if args else 2
    if args[0] == "--version":
        print(f"telescale {__version__}")
        return 0
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(
            f"error: subcommand {name!r} is invalid: expected one of {', '.join(COMMANDS)}",
            file=sys.stderr,
        )
        return 2
    try:
        module = importlib.import_module(COMMANDS[name][0])
        sys.argv[0] = f"telescale {name}"  # argparse's prog, where a parser does not set its own
        return int(module.main(rest) or 0)
    except KeyboardInterrupt:  # before a command's own handler is in place, or a second signal
        print("interrupted: stopped before anything was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
