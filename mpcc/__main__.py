"""``python -m mpcc``: the command line of :mod:`mpcc.cli`."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
