"""Usage: python scripts/bench_trial.py [--against REV] [--repeats 3] [--jobs 1] [--seed 0]

The command lives in :mod:`telescale.commands.bench` (``telescale bench --help``); this file keeps
``python scripts/bench_trial.py`` working as before.
"""

import sys

try:
    from telescale.commands.bench import main  # noqa: F401
except KeyboardInterrupt:  # a signal while the package loads: nothing was written yet
    sys.stderr.write("interrupted: stopped before anything was written\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
