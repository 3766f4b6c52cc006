"""Usage: python scripts/run_trial.py --mode velocity --delay 750 [--out r.json] [--log r.npz] [--video r.mp4]

The command lives in :mod:`telescale.commands.trial` (``telescale trial --help``); this file keeps
``python scripts/run_trial.py`` working as before.
"""

import sys

try:
    from telescale.commands.trial import build_parser, main  # noqa: F401
except KeyboardInterrupt:  # a signal while the package loads: nothing was written yet
    sys.stderr.write("interrupted: stopped before anything was written\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
