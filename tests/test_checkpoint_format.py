"""A checkpoint written by skfric 0.1.0 (before the adaptive integrator added an energy
accumulator and two time-series columns) still resumes, bit for bit.

``tests/data/checkpoint_0.1.0/`` holds the final checkpoint of
``skfric run --L 0.3 --W 0.3 --u-end 0.0005 --threads 1 --checkpoint-every 1000000000``
written by that version (30 kB). A campaign's interrupted runs must go on after an upgrade.
"""

import shutil
from pathlib import Path

import numpy as np

from skfric import Simulation, checkpoint

OLD = Path(__file__).parent / "data" / "checkpoint_0.1.0"


def test_an_earlier_checkpoint_resumes_bit_for_bit(tmp_path):
    folder = tmp_path / "checkpoints"
    shutil.copytree(OLD, folder)
    data = checkpoint.latest(folder, required=True)
    params = data["params"].replace(u_end=8e-4)
    resumed = Simulation.from_checkpoint(data, params).run(threads=1)
    whole = Simulation(params).run(threads=1)
    for name, values in whole.series.items():
        np.testing.assert_array_equal(resumed.series[name], values, err_msg=name)
    # the columns the earlier layout lacked: no numerical dissipation, the fixed step
    assert not resumed.series["numerical_dissipation"].any()
    assert np.all(resumed.series["dt"] == resumed.summary["dt"])
