"""Two cases on one thread each, or one case on two threads: which finishes a campaign first.

Usage (dimensionless units H = rho = E = 1)::

    python benchmarks/cases_per_core.py --L 8 --W 1 --dx 0.1 --u-end 0.004
    python benchmarks/cases_per_core.py --L 1 --W 2 --dx 0.05 --u-end 0.001

Runs the same case (``skfric run``, static relaxation, explicit loop) three ways on the
machine's two cores: alone on one thread, twice at once on one thread each, and alone on
two threads; the loop's own time per step (``step_us`` of ``summary.json``, relaxation and
assembly excluded) is read from each run. Repeats alternate the three ways, and the medians
are printed with the throughput of each way in steps per second for the whole machine. The
machine is shared: run it with nothing else running, and read the ratios, not the times.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def _start(case: list[str], threads: int, out: Path) -> subprocess.Popen:
    env = {**os.environ, "NUMBA_NUM_THREADS": "2", "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "skfric", "run", *case, "--relax", "static",
           "--threads", str(threads), "--quiet", "--force", "--out", str(out)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)


def _step_us(procs: list[tuple[subprocess.Popen, Path]]) -> list[float]:
    times = []
    for proc, out in procs:
        if proc.wait() != 0:
            raise RuntimeError(f"skfric run failed (exit {proc.returncode}) for {out}")
        times.append(json.loads((out / "summary.json").read_text())["step_us"])
    return times


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--L", default="8")
    ap.add_argument("--W", default="1")
    ap.add_argument("--dx", default="0.1")
    ap.add_argument("--p-ext", default="0.008")
    ap.add_argument("--u-end", default="0.004", help="rod displacement of each run "
                    "(0.004 at H/10 is about 200,000 steps)")
    ap.add_argument("--repeats", type=int, default=2)
    a = ap.parse_args(argv)
    case = ["--L", a.L, "--W", a.W, "--dx", a.dx, "--p-ext", a.p_ext, "--u-end", a.u_end]
    alone, pair, two = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for _ in range(a.repeats):
            alone += _step_us([(_start(case, 1, root / "alone"), root / "alone")])
            runs = [(_start(case, 1, root / f"pair{i}"), root / f"pair{i}") for i in (0, 1)]
            pair += _step_us(runs)
            two += _step_us([(_start(case, 2, root / "two"), root / "two")])
    # way: (median us/step, the machine's steps/s with that many cases at once)
    ways = {way: (statistics.median(t), at_once * 1e6 / statistics.median(t)) for way, t, at_once
            in (("alone, 1 thread", alone, 1), ("two at once, 1 thread each", pair, 2),
                ("alone, 2 threads", two, 1))}
    print(f"case: {' '.join(case)} (medians of {a.repeats} runs; pair: {2 * a.repeats})")
    print(f"{'way':30s} {'us/step':>9s} {'machine steps/s':>16s}")
    for way, (us, per_s) in ways.items():
        print(f"{way:30s} {us:9.1f} {per_s:16.0f}")
    (us_pair, per_s_pair), (us_two, per_s_two) = (ways["two at once, 1 thread each"],
                                                  ways["alone, 2 threads"])
    print(f"throughput, one case on 2 threads / two cases on 1 thread: "
          f"{per_s_two / per_s_pair:.2f}")
    print(f"time to finish one case, 2 threads against 1 thread beside another case: "
          f"{us_two / us_pair:.2f}")


if __name__ == "__main__":
    main()
