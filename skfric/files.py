"""Writing files so that a killed process leaves the old file or the new one, never half."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomic(path, write) -> Path:
    """Write ``path`` through a temporary file beside it, then rename it into place.

    Parameters
    ----------
    path : str or Path
        The file to (re)place.
    write : callable
        ``write(tmp_path)`` writes the whole content to ``tmp_path`` (a ``Path`` in the same
        folder, so that the rename stays on one file system and is atomic).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)
    return path


__all__ = ["write_atomic"]
