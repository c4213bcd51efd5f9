"""The one list syntax of every ``skfric`` subcommand.

A flag that takes several values accepts them separated by spaces, by commas, or both:
``--p-ext 0.004 0.012``, ``--p-ext 0.004,0.012`` and ``--p-ext 0.004, 0.012`` give the same
list. Friction-law specs contain commas of their own (``coulomb:mu_s=0.38,mu_k=0.1``), so a
list of laws is separated by spaces only.
"""

from __future__ import annotations

import argparse


def split_values(tokens, kind=float, flag: str = "value", commas: bool = True) -> list:
    """Values of a list flag from its command-line tokens.

    Parameters
    ----------
    tokens : str or sequence of str
        What followed the flag on the command line.
    kind : callable
        Converts one value (``float``, ``int``, ``str``, ...).
    flag : str
        The flag's name, for error messages.
    commas : bool
        Also split each token at commas.

    Raises
    ------
    ValueError
        For an empty list or a value that ``kind`` rejects (naming the flag).
    """
    if isinstance(tokens, str):
        tokens = [tokens]
    parts = []
    for token in tokens:
        parts.extend(token.split(",") if commas else [token])
    parts = [p.strip() for p in parts if p.strip()]
    if not parts:
        raise ValueError(f"{flag} needs at least one value")
    try:
        return [kind(p) for p in parts]
    except ValueError:
        name = getattr(kind, "__name__", "value")
        raise ValueError(f"{flag} {' '.join(tokens)!r}: each value must be a {name} "
                         "(separate values by spaces or commas)") from None


class ListArg(argparse.Action):
    """``argparse`` action of a list flag: ``add_argument("--p-ext", action=ListArg,
    kind=float)``; the parsed value is a list (see :func:`split_values`)."""

    def __init__(self, option_strings, dest, kind=float, commas: bool = True, nargs="+",
                 **kwargs):
        super().__init__(option_strings, dest, nargs=nargs, **kwargs)
        self.kind, self.commas = kind, commas

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            setattr(namespace, self.dest,
                    split_values(values, self.kind, option_string or self.dest, self.commas))
        except ValueError as err:
            parser.error(str(err))
