"""Choosing the numba thread count while a run goes.

On a 2-core machine a second thread speeds the step up ~1.7x, but when another process holds
the other core every parallel region (one per step) can stall for milliseconds, and the run
gets up to ~100x slower. The results do not depend on the thread count (the parallel loops
have no reductions), so a run can switch at any step. :class:`ThreadTuner` times each chunk
of steps, tries every count once, then keeps the fastest and now and then measures the
others again, less and less often while they keep losing.
"""

from __future__ import annotations

import numba


class ThreadTuner:
    """Pick the fastest thread count from the measured time per step.

    Parameters
    ----------
    threads : int or "auto"
        A fixed count, or ``"auto"`` to choose among ``1 .. numba.get_num_threads()``.
    retry_every : int
        Chunks between two trials of another count at first; doubled after each trial the
        other count loses.
    """

    def __init__(self, threads="auto", retry_every: int = 20):
        top = numba.get_num_threads()
        if threads == "auto":
            self.candidates = list(range(top, 0, -1))
        elif isinstance(threads, int) and 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
            self.candidates = [threads]
        else:
            raise ValueError(f"threads = {threads!r} must be 'auto' or an int in "
                             f"[1, {numba.config.NUMBA_NUM_THREADS}]")
        self.initial = top
        self.retry_every = retry_every
        self.cost: dict[int, float] = {}  # seconds per step, latest measurement per count
        self.current = self.candidates[0]
        self.trial = False
        self.next_trial = len(self.candidates) + retry_every
        self.chunks = 0
        numba.set_num_threads(self.current)

    def measured(self, seconds: float, steps: int) -> None:
        """Record the time of the chunk just run and set the count for the next one."""
        if steps <= 0:
            return
        self.cost[self.current] = seconds / steps
        self.chunks += 1
        best = min(self.cost, key=self.cost.get)
        if self.trial and best != self.current:
            self.retry_every *= 2  # the trial lost: try again later
        self.trial = False
        untried = [c for c in self.candidates if c not in self.cost]
        if untried:
            self.current = untried[0]
        elif self.chunks >= self.next_trial and len(self.candidates) > 1:
            others = [c for c in self.candidates if c != best]
            self.current = others[self.chunks % len(others)]
            self.trial = True
            self.next_trial = self.chunks + self.retry_every
        else:
            self.current = best
        numba.set_num_threads(self.current)

    def restore(self) -> None:
        """Set the thread count back to what it was before the run."""
        numba.set_num_threads(self.initial)
