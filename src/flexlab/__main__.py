"""``python -m flexlab``: the command line (the same as ``flexlab``)."""

import sys

from flexlab.cli import main

if __name__ == "__main__":
    sys.exit(main())
