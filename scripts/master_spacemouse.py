"""Usage: python scripts/master_spacemouse.py [--host 127.0.0.1] [--port 47815] [--rate 200]

The command lives in :mod:`telescale.commands.spacemouse` (``telescale spacemouse --help``); this file keeps
``python scripts/master_spacemouse.py`` working as before.
"""

import sys

from telescale.commands.spacemouse import main  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
