"""``python -m skfric.cli``: the same command line as the ``skfric`` script."""

import sys

from skfric.cli import main

if __name__ == "__main__":
    sys.exit(main())
