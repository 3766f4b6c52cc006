"""Usage: python scripts/run_study.py --participants 17 --delays 0,750 --seed 0 --out study/

The command lives in :mod:`telescale.commands.study` (``telescale study --help``); this file keeps
``python scripts/run_study.py`` working as before.
"""

import sys

from telescale.commands.study import build_parser, main  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
