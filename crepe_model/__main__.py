"""``python -m crepe_model ...``: the ``crepe`` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
