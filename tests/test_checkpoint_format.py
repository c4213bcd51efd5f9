"""A checkpoint written by skfric 0.1.0 (before the adaptive integrator added an energy
accumulator and two time-series columns) still resumes, as the run that wrote it goes on.

Bit for bit on a machine whose floating point rounds as the writer's did; elsewhere the
energies differ from a fresh run in their last bits (1e-16 relative: their sums round
differently on another CPU), so the comparison allows 1e-13, far below anything a
restore that lost or misplaced a field would give.

``tests/data/checkpoint_0.1.0/`` holds the final checkpoint of
``skfric run --L 0.3 --W 0.3 --u-end 0.0005 --threads 1 --checkpoint-every 1000000000``
written by that version (30 kB). A campaign's interrupted runs must go on after an upgrade.
"""

import shutil
from pathlib import Path

import numpy as np

from skfric import Simulation, checkpoint

OLD = Path(__file__).parent / "data" / "checkpoint_0.1.0"


def test_an_earlier_checkpoint_resumes_as_its_run_goes_on(tmp_path):
    folder = tmp_path / "checkpoints"
    shutil.copytree(OLD, folder)
    data = checkpoint.latest(folder, required=True)
    params = data["params"].replace(u_end=8e-4)
    resumed = Simulation.from_checkpoint(data, params).run(threads=1)
    # the run that wrote it, with its step: on another machine the stable step's last bits
    # may differ, and the resumed run keeps the checkpoint's
    whole = Simulation(params.replace(numerics__dt=data["meta"]["dt"])).run(threads=1)
    for name, values in whole.series.items():
        np.testing.assert_allclose(resumed.series[name], values, rtol=1e-13, atol=0.0,
                                   err_msg=name)
    # the columns the earlier layout lacked: no numerical dissipation, the fixed step
    assert not resumed.series["numerical_dissipation"].any()
    assert np.all(resumed.series["dt"] == resumed.summary["dt"])
