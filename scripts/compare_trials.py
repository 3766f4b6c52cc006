"""Usage: python scripts/compare_trials.py BEFORE.jsonl AFTER.jsonl [--tolerance 0.10] [--alpha 0.05]

The command lives in :mod:`telescale.commands.compare` (``telescale compare --help``); this file keeps
``python scripts/compare_trials.py`` working as before.
"""

import sys

try:
    from telescale.commands.compare import main  # noqa: F401
except KeyboardInterrupt:  # a signal while the package loads: nothing was written yet
    sys.stderr.write("interrupted: stopped before anything was written\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
