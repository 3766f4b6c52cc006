"""``python -m telescale``: the same front door as the ``telescale`` command."""

import sys

from telescale.cli import main

sys.exit(main())
