"""Usage: python scripts/master_keyboard.py [--host 127.0.0.1] [--port 47815] [--rate 200]

The command lives in :mod:`telescale.commands.keyboard` (``telescale keyboard --help``); this file keeps
``python scripts/master_keyboard.py`` working as before.
"""

import sys

try:
    from telescale.commands.keyboard import main  # noqa: F401
except KeyboardInterrupt:  # a signal while the package loads: nothing was written yet
    sys.stderr.write("interrupted: stopped before anything was written\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
