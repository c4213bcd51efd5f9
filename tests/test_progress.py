"""The progress line of a long stage: its time left is extrapolated from this process's rate."""

import io

from skfric import progress


def _line(monkeypatch, start, value, elapsed_s, total=1.0):
    clock = iter([100.0, 100.0 + elapsed_s])
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    out = io.StringIO()
    bar = progress.Progress("U", total=total, stream=out, every_s=0.0, start=start)
    bar.update(value)
    return out.getvalue().strip()


def test_a_fresh_stage_extrapolates_from_zero(monkeypatch):
    # a quarter of the way in 60 s: three quarters are 180 s more
    assert _line(monkeypatch, 0.0, 0.25, 60.0) == "U: 0.25/1 [01:00, about 03:00 left]"


def test_a_resumed_stage_extrapolates_from_where_it_started(monkeypatch):
    # resumed at 0.8, at 0.85 after 60 s: the 0.15 left take 180 s, not 60 x 0.15 / 0.85
    assert _line(monkeypatch, 0.8, 0.85, 60.0) == "U: 0.85/1 [01:00, about 03:00 left]"


def test_no_time_left_before_the_stage_has_moved(monkeypatch):
    assert _line(monkeypatch, 0.8, 0.8, 60.0) == "U: 0.8/1 [01:00]"


def test_the_last_line_of_a_stage_that_ended_early_has_no_time_left(monkeypatch):
    """A run stopped by its events before its total: the closing line is a record of
    where it ended, not an estimate of a time that will not be spent."""
    clock = iter([100.0, 160.0, 160.0])
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    out = io.StringIO()
    bar = progress.Progress("U", total=1.0, stream=out, every_s=0.0)
    bar.update(0.25)
    bar.close()
    assert out.getvalue().splitlines() == ["U: 0.25/1 [01:00, about 03:00 left]",
                                           "U: 0.25/1 [01:00]"]


def test_the_time_left_is_to_where_the_stage_is_expected_to_end(monkeypatch):
    """A run capped at its eighth bulk slip, expected at U = 0.25 of u_end = 0.4: at 0.1 in
    60 s from 0, the line gives the 0.15 left to 0.25 (90 s) and names that end, not the
    0.3 left to 0.4 (180 s); an aim beyond the total is the total."""
    clock = iter([100.0, 160.0, 160.0])
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    out = io.StringIO()
    bar = progress.Progress("U", total=0.4, stream=out, every_s=0.0)
    bar.update(0.1, "bulk 3/8", aim=0.25)
    bar.update(0.1, "bulk 3/8", aim=0.5)
    assert out.getvalue().splitlines() == [
        "U: 0.1/0.4, bulk 3/8 [01:00, about 01:30 left to U 0.25]",
        "U: 0.1/0.4, bulk 3/8 [01:00, about 03:00 left]"]
