"""Usage: python scripts/render_trial.py LOG.npz --video FILE [--view split] [--size 1280x720]

The command lives in :mod:`telescale.commands.render` (``telescale render --help``); this file keeps
``python scripts/render_trial.py`` working as before.
"""

import sys

from telescale.commands.render import main  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
