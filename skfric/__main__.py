"""``python -m skfric``: the same command line as the ``skfric`` script."""

from skfric.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
