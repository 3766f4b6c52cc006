"""Usage: python scripts/tune_scaling.py --mode velocity --delay 750 --out tuned/ [--participants 4]

The command lives in :mod:`telescale.commands.tune` (``telescale tune --help``); this file keeps
``python scripts/tune_scaling.py`` working as before.
"""

import sys

try:
    from telescale.commands.tune import build_parser, main  # noqa: F401
except KeyboardInterrupt:  # a signal while the package loads: nothing was written yet
    sys.stderr.write("interrupted: stopped before anything was written\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
