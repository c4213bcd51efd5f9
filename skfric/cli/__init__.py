"""The ``skfric`` command line: ``run``, ``bench``, ``theory``, ``figures`` and ``sweep``.

One module per subcommand, each with ``add_parser(subparsers)`` and ``main(args)``; the
settings of a run have one table of flags (:mod:`skfric.cli.settings`) that ``run`` and
``sweep`` share, and every list flag has the one syntax of :mod:`skfric.cli.arglist`.
"""

from __future__ import annotations

import argparse

from .. import __version__
from ..optional import MissingExtraError
from . import bench, figures, run, sweep, theory

#: The subcommands in the order of ``skfric --help``.
SUBCOMMANDS = {"run": run, "bench": bench, "theory": theory, "figures": figures,
               "sweep": sweep}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``skfric`` with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="skfric", description="Frictional sliding of a 3D viscoelastic block on a rigid "
        "substrate (FEM): run the block, sweep cases, the 1D theory, the paper's figures.")
    parser.add_argument("--version", action="version", version=f"skfric {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in SUBCOMMANDS.values():
        module.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Run ``skfric`` with the arguments ``argv`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The subcommand's exit status. Invalid input (a ``ValueError``, or an optional
        package that is not installed) exits with status 2 and ``skfric <command>: error:
        ...`` on stderr, without a traceback.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return SUBCOMMANDS[args.command].main(args)
    except (ValueError, MissingExtraError) as err:
        parser.exit(2, f"skfric {args.command}: error: {err}\n")


__all__ = ["main", "build_parser", "SUBCOMMANDS"]
