"""Off-screen pyvista renderings write real pictures (no display needed)."""

import numpy as np
import pytest
from PIL import Image

from skfric import Result, viz


def _synthetic(n_snap=3, W=2.0, L=1.0, dx=0.125):
    """A result with a regular bottom grid; the precursor (slip) covers y < (k+1) L / 4 in
    snapshot k; the row y = 0 lifts (p = 0) in every snapshot."""
    xs, ys = np.arange(0, W + 1e-9, dx), np.arange(0, L + 1e-9, dx)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    x, y = X.ravel(), Y.ravel()
    snaps = {k: [] for k in ("p", "sigma_fric", "fric_over_p", "slip_speed", "slip")}
    for k in range(n_snap):
        slip = y < (k + 1) * L / 4
        p = np.where(y == 0, 0.0, 0.006)
        ratio = np.where(slip, 0.38, 0.1)
        snaps["slip"].append(slip & (p > 0))
        snaps["p"].append(p)
        snaps["sigma_fric"].append(ratio * p)
        snaps["fric_over_p"].append(np.where(p > 0, ratio, np.nan))
        snaps["slip_speed"].append(np.where(slip, 1e-5, 0.0))
    interface = {k: np.array(v) for k, v in snaps.items()}
    interface.update(x=x, y=y, area=np.full(x.size, dx * dx), U=1e-3 * np.arange(1, n_snap + 1),
                     t=50.0 * np.arange(1, n_snap + 1))
    U = np.linspace(0, 4e-3, 50)
    series = {"U": U, "ratio": 0.1 + 50 * U}
    summary = {"params": {"geometry": {"L": L, "W": W, "H": 1.0, "dx": dx},
                          "law": {"name": "velocity-weakening", "mu_s": 0.38, "mu_k": 0.1}}}
    return Result(summary=summary, series=series, interface=interface)


def _rgb(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def _yellow(img):
    return (img[..., 0] > 200) & (img[..., 1] > 180) & (img[..., 2] < 90)


def _purple(img):  # viridis' low end
    return (img[..., 0] < 90) & (img[..., 1] < 40) & (img[..., 2] > 60)


def test_slip_map_is_not_blank_and_has_the_rod_side_down(tmp_path):
    r = _synthetic()
    path = viz.render_interface(r, tmp_path / "slip.png", field="slip", snapshot=1)
    img = _rgb(path)
    assert img.shape[0] > 100 and img.std() > 20
    yellow, purple = _yellow(img), _purple(img)
    assert yellow.sum() > 1000 and purple.sum() > 1000
    # slip is y < L/2 (less the lifted row): in the paper's view (y up) it lies below the stick
    rows_yellow = np.nonzero(yellow.any(axis=1))[0]
    rows_purple = np.nonzero(purple.any(axis=1))[0]
    assert np.median(rows_yellow) > np.median(rows_purple)  # image rows grow downwards
    # the slip covers about 3/8 of the block (rows 1..3 of 8 at dx = 1/8), the stick 1/2
    assert yellow.sum() / purple.sum() == pytest.approx((3 / 8) / (1 / 2), rel=0.25)


def test_ratio_map_leaves_the_lifted_row_white(tmp_path):
    r = _synthetic()
    img = _rgb(viz.render_interface(r, tmp_path / "ratio.png", field="fric_over_p"))
    yellow = _yellow(img)
    cols = np.nonzero(yellow.any(axis=0))[0]
    rows = np.nonzero(yellow.any(axis=1))[0]
    # just below the lowest yellow row (slip at sigma/p = mu_S) the lifted row is white
    below = img[rows.max() + 3, cols.min() + 5: cols.max() - 5]
    assert np.all(below > 240)


def test_animation_has_one_frame_per_snapshot(tmp_path):
    r = _synthetic(n_snap=3)
    path = viz.animate_interface(r, tmp_path / "anim.gif")
    gif = Image.open(path)
    assert gif.n_frames == 3
    frames = []
    for k in range(3):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB")).astype(int))
    assert np.abs(frames[2] - frames[0]).mean() > 1  # the precursor grows
    with pytest.raises(ValueError, match="suffix"):
        viz.animate_interface(r, tmp_path / "anim.avi")


def test_deformed_block_render(tmp_path):
    from skfric import vtk
    from skfric.mesh import build_mesh
    from conftest import small_params
    params = small_params()
    block = build_mesh(params.geometry, params.loading)
    x = block.mesh.p.T
    u = (1e-3 * np.column_stack([x[:, 2], np.zeros(len(x)), -x[:, 2]])).ravel()  # shear
    nb = block.bottom_nodes.size
    vtk.write_frames(tmp_path, block, params.material,
                     [dict(u=u, v=0 * u, normal=np.ones(nb), traction=np.zeros((nb, 2)),
                           speed=np.zeros(nb), t=0.0, U=0.0)], slip_threshold=1.0)
    img = _rgb(viz.render_block(tmp_path / "block_00000.vtu", tmp_path / "block.png"))
    assert img.std() > 20
    assert ((img.sum(axis=2) < 600)).mean() > 0.1  # the block covers a good part of the view


def test_bad_snapshot_and_field(tmp_path):
    r = _synthetic()
    with pytest.raises(ValueError, match="snapshot"):
        viz.render_interface(r, tmp_path / "x.png", snapshot=5)
    with pytest.raises(ValueError, match="field"):
        viz.render_interface(r, tmp_path / "x.png", field="nope")


def test_missing_pyvista_names_the_viz_extra():
    """Catches a missing pyvista that fails with a bare ModuleNotFoundError (or at import of
    skfric.viz) instead of naming the ``viz`` extra."""
    import subprocess
    import sys

    code = ("import sys\n"
            "sys.modules['pyvista'] = None  # as if it were not installed\n"
            "from skfric import viz\n"
            "try:\n"
            "    viz.render_interface(None, 'map.png')\n"
            "except ImportError as err:\n"
            "    print(err)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert "'pyvista'" in out.stdout and "pip install 'skfric[viz]'" in out.stdout
