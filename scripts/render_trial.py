"""Usage: python scripts/render_trial.py LOG.npz --video FILE [--view split] [--size 1280x720]

The command lives in :mod:`telescale.commands.render` (``telescale render --help``); this file keeps
``python scripts/render_trial.py`` working as before.
"""

import sys

try:
    from telescale.commands.render import main  # noqa: F401
except KeyboardInterrupt:  # a signal while the package loads: nothing was written yet
    sys.stderr.write("interrupted: stopped before anything was written\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
