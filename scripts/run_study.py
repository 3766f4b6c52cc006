"""Usage: python scripts/run_study.py --participants 17 --delays 0,750 --seed 0 --out study/

The command lives in :mod:`telescale.commands.study` (``telescale study --help``); this file keeps
``python scripts/run_study.py`` working as before.
"""

import sys

try:
    from telescale.commands.study import build_parser, main  # noqa: F401
except KeyboardInterrupt:  # a signal while the package loads: nothing was written yet
    sys.stderr.write("interrupted: stopped before anything was written\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
