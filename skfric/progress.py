"""Progress of long stages (relaxation, loading, sweeps) on standard error.

On a terminal it is a tqdm bar. Anywhere else (a batch log, a pipe, a file) a bar's carriage
returns would pile up megabytes of text, so it writes one plain line at most every
``every_s`` seconds instead, and a last line when the stage ends.
"""

from __future__ import annotations

import math
import sys
import time


def _clock(seconds: float) -> str:
    seconds = int(seconds)
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """Progress of one stage, towards ``total`` (or open-ended when ``total`` is None).

    Parameters
    ----------
    desc : str
        What is progressing (``"U"``, ``"relaxation t"``, ``"sweep"``).
    total : float or None
        Value at which the stage is complete; None for a stage of unknown length (no
        percentage or time left is shown).
    enabled : bool
        False shows nothing (every method is then a no-op).
    every_s : float
        Seconds between two lines when the stream is not a terminal.
    stream : file or None
        Where to write; None means ``sys.stderr``.
    time_left : bool
        Show the time left, extrapolated from the progress so far (off for a caller that
        puts a better estimate into the status text).
    start : float
        The value the stage starts from in this process (a resumed run's ``U``): the time
        left is extrapolated from the rate since then, not from the whole value.
    """

    def __init__(self, desc: str, total: float | None = None, enabled: bool = True,
                 every_s: float = 5.0, stream=None, time_left: bool = True,
                 start: float = 0.0):
        self.desc, self.total, self.every_s = desc, total, every_s
        self.time_left, self.start = time_left, float(start)
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.value = self.start
        self.status = ""
        self.aim = total  # where the time left is extrapolated to
        self._t0 = time.monotonic()  # when this process began the stage
        self._last_line = -math.inf
        self._bar = None
        if enabled and _is_terminal(self.stream):
            from tqdm import tqdm
            # tqdm puts ", " before the postfix, which holds the time left (``aim`` may lie
            # before ``total``, where tqdm's own estimate would not know of it)
            fmt = ("{desc}: {bar}| [{elapsed}{postfix}]" if total is not None
                   else "{desc} [{elapsed}{postfix}]")
            self._bar = tqdm(total=total, desc=desc, bar_format=fmt, file=self.stream,
                             dynamic_ncols=True, initial=self.start)

    def update(self, value: float, status: str = "", aim: float | None = None) -> None:
        """Set the progress to ``value`` (absolute, not an increment) and the status text.

        ``aim``, where given, is where the stage is now expected to end, before ``total``
        (a run that stops at its last bulk slip): the time left is extrapolated to it, and
        the line says so. None keeps ``total``."""
        if not self.enabled:
            return
        self.value = float(value)
        self.status = status
        self.aim = self.total if aim is None or self.total is None else min(aim, self.total)
        if self._bar is not None:
            shown = self.value if self.total is None else min(self.value, self.total)
            self._bar.n = shown
            self._bar.set_postfix_str(self._text() + self._left(time.monotonic()),
                                      refresh=True)
            return
        now = time.monotonic()
        if now - self._last_line >= self.every_s:
            self._write_line(now)

    def close(self) -> None:
        """End the stage: close the bar, or write its last line."""
        if not self.enabled:
            return
        if self._bar is not None:  # as the plain last line: no time left
            self._bar.set_postfix_str(self._text(), refresh=False)
            self._bar.close()
            self._bar = None
        else:
            self._write_line(time.monotonic(), final=True)
        self.enabled = False

    def _text(self) -> str:
        total = "" if self.total is None else f"/{self.total:.4g}"
        return f"{self.value:.6g}{total}" + (f", {self.status}" if self.status else "")

    def _left(self, now: float) -> str:
        """``", about H:MM:SS left"``, at the rate since the stage began in this process,
        to ``aim`` (named where it is not ``total``); empty before the stage has moved."""
        if not (self.time_left and self.aim and self.start < self.value < self.aim):
            return ""
        left = (now - self._t0) * (self.aim - self.value) / (self.value - self.start)
        to = "" if self.aim == self.total else f" to {self.desc} {self.aim:.4g}"
        return f", about {_clock(left)} left{to}"

    def _write_line(self, now: float, final: bool = False) -> None:
        self._last_line = now
        # a stage that ended before its total (a run stopped by its events) has none left
        left = "" if final else self._left(now)
        line = f"{self.desc}: {self._text()} [{_clock(now - self._t0)}{left}]"
        print(line, file=self.stream, flush=True)


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
