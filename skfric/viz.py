"""Off-screen pyvista renderings: interface maps, the deformed block, interface animations.

Needs the ``viz`` extra (``pip install 'skfric[viz]'``: pyvista and VTK); pyvista is imported
on first use, so importing this module works without it. Nothing here needs a display. pyvista's VTK wheel (VTK >= 9.4) picks its OpenGL window at run
time: X11 when ``DISPLAY`` is set, else EGL, else OSMesa. On a headless Debian/Ubuntu machine
EGL with Mesa's software rasteriser (llvmpipe) works after
``apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri``; :func:`configure_offscreen`
then selects EGL up front (which also silences VTK's "bad X server connection" warning).

* :func:`interface_mesh` -- the bottom face as a pyvista quad mesh carrying one snapshot;
* :func:`render_interface` -- one interface map (``slip``, ``fric_over_p``, ``p``, ...) to PNG;
* :func:`render_block` -- the deformed block of a VTK frame (:mod:`skfric.vtk`) to PNG;
* :func:`animate_interface` -- the Supplementary Videos S1/S2: ``F_T/F_N`` against ``U``
  beside the slip region, ``sigma_fric/p`` and ``p`` maps, one frame per snapshot, as an
  animated GIF (Pillow) or MP4 (needs ``imageio`` with ``imageio-ffmpeg``).

Maps use the paper's coordinates: ``x/H`` across, ``y/H`` along the push, rod at ``y = 0``.
"""

from __future__ import annotations

import ctypes.util
import os
from pathlib import Path

import numpy as np

from .interface import SNAPSHOT_FIELDS
from .optional import require
from .params import count

#: Colour maps and ranges of the interface fields: (cmap, vmin, vmax or None for the data's
#: max, or a law key to read the limit from, title).
FIELD_STYLE = {
    "slip": ("viridis", 0.0, 1.0, "slip"),
    "fric_over_p": ("viridis", 0.0, "mu_s", "sigma_fric / p"),
    "p": ("magma", 0.0, None, "p"),
    "sigma_fric": ("viridis", 0.0, None, "sigma_fric"),
    "slip_speed": ("plasma", 0.0, None, "slip speed"),
}


def configure_offscreen():
    """Prepare pyvista for off-screen rendering and return the module.

    Without ``DISPLAY``, and unless ``VTK_DEFAULT_OPENGL_WINDOW`` is already set, selects the
    EGL window when ``libEGL`` is installed (forcing a window type disables VTK's fallback, so
    it is done only when that window can open).
    """
    if not os.environ.get("DISPLAY") and "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
        if ctypes.util.find_library("EGL"):
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"
    pv = require("pyvista", "viz", "skfric.viz")
    pv.OFF_SCREEN = True
    return pv


def _snapshot_index(snap: dict, snapshot: int | None, U: float | None) -> int:
    n = np.size(snap.get("U", []))
    if n == 0:
        raise ValueError("the result holds no interface snapshots (run with --snapshot-u)")
    if U is not None:
        return int(np.argmin(np.abs(np.asarray(snap["U"]) - U)))
    k = -1 if snapshot is None else int(snapshot)
    if not -n <= k < n:
        raise ValueError(f"snapshot = {snapshot!r} is outside the allowed range [{-n}, {n - 1}]")
    return k % n


def _cell_edges(v: np.ndarray) -> np.ndarray:
    """Edges of the cells centred on the sorted node coordinates ``v`` (clipped to the block):
    each node owns the patch half way to its neighbours, the support of its tributary area."""
    return np.concatenate([v[:1], 0.5 * (v[:-1] + v[1:]), v[-1:]])


def interface_mesh(result, snapshot: int | None = None, U: float | None = None):
    """The bottom face (z = 0) as a pyvista grid with one snapshot's fields.

    Each bottom node is drawn as the flat patch around it (half way to its neighbours), so a
    slip mask stays sharp and the lifted nodes (``p = 0``, ``sigma_fric/p`` undefined) are
    white patches, as in the paper's maps.

    Parameters
    ----------
    result : skfric.results.Result
        With interface snapshots (``result.interface``).
    snapshot : int or None
        Snapshot index (negative counts from the end); None: the last.
    U : float or None
        Take the snapshot nearest this rod displacement instead (length units).

    Returns
    -------
    pyvista.RectilinearGrid
        Coordinates ``x/H``, ``y/H`` (z = 0); cell data: every field of the snapshot, one
        cell per bottom node (``slip`` as 0/1 float); field data ``U`` and ``t``.
    """
    pv = configure_offscreen()
    snap = result.interface
    k = _snapshot_index(snap, snapshot, U)
    H = result.summary["params"]["geometry"]["H"]
    x, y = np.asarray(snap["x"], float), np.asarray(snap["y"], float)
    xs, ys = np.unique(np.round(x, 12)), np.unique(np.round(y, 12))
    if xs.size * ys.size != x.size:
        raise ValueError(f"the {x.size} bottom nodes do not form a regular grid "
                         f"({xs.size} x {ys.size})")
    ix = np.searchsorted(xs, np.round(x, 12))
    iy = np.searchsorted(ys, np.round(y, 12))
    # VTK orders cells x fastest: node (ix, iy) -> cell iy * nx + ix
    order = np.empty(x.size, dtype=np.int64)
    order[iy * xs.size + ix] = np.arange(x.size)
    mesh = pv.RectilinearGrid(_cell_edges(xs) / H, _cell_edges(ys) / H, np.zeros(1))
    for name in SNAPSHOT_FIELDS:
        if name in snap:
            mesh.cell_data[name] = np.asarray(snap[name][k], dtype=float)[order]
    mesh.field_data["U"] = [float(snap["U"][k])]
    mesh.field_data["t"] = [float(snap["t"][k])] if "t" in snap else [np.nan]
    mesh.field_data["node_order"] = order
    return mesh


def _style(field: str, law: dict, values: np.ndarray):
    cmap, vmin, vmax, title = FIELD_STYLE.get(field, ("viridis", None, None, field))
    if isinstance(vmax, str):
        vmax = law.get(vmax)
    finite = values[np.isfinite(values)]
    if vmin is None:
        vmin = float(finite.min()) if finite.size else 0.0
    if vmax is None:
        vmax = float(finite.max()) if finite.size else 1.0
    if vmax <= vmin:
        vmax = vmin + 1.0 if vmin == 0 else vmin * (1 + 1e-6) + 1e-12
    return cmap, (vmin, vmax), title


_BAR = {"vertical": False, "position_x": 0.15, "position_y": 0.04, "width": 0.7,
        "height": 0.06, "color": "black", "title_font_size": 14, "label_font_size": 12,
        "n_labels": 3, "fmt": "%.3g"}


def _add_map(plotter, mesh, field, law, values=None, title_text=None):
    """One map on the current subplot; ``values`` fix the colour range (default: the mesh's)."""
    values = np.asarray(mesh.cell_data[field] if values is None else values, dtype=float)
    cmap, clim, title = _style(field, law, values)
    plotter.add_mesh(mesh, scalars=field, preference="cell", cmap=cmap, clim=clim,
                     nan_color="white", show_edges=False, lighting=False,
                     scalar_bar_args=dict(_BAR, title=title))
    # the block's outline keeps the white (lifted) patches visible against the background
    plotter.add_mesh(mesh.outline(), color="black", line_width=1)
    if title_text:
        plotter.add_text(title_text, font_size=9, color="black", position="upper_edge")
    plotter.set_background("white")
    plotter.view_xy()
    # leave room for the colour bar below the map
    plotter.camera.zoom(0.85)


def render_interface(result, path, field: str = "fric_over_p", snapshot: int | None = None,
                     U: float | None = None, window_size=(800, 600)) -> Path:
    """Render one interface map off-screen to PNG.

    Parameters
    ----------
    result : skfric.results.Result
    path : path
        The ``.png`` to write.
    field : str
        One of the snapshot fields: ``slip`` (yellow = slipping), ``fric_over_p``
        (``[0, mu_S]``, white where ``p = 0``), ``p``, ``sigma_fric``, ``slip_speed``, ...
    snapshot, U
        Which snapshot (see :func:`interface_mesh`).
    window_size : (int, int)
        Pixels.

    Returns
    -------
    Path
    """
    pv = configure_offscreen()
    mesh = interface_mesh(result, snapshot, U)
    if field not in mesh.cell_data:
        raise ValueError(f"field = {field!r} is not a snapshot field: "
                         f"{sorted(mesh.cell_data.keys())}")
    law = result.summary["params"]["law"]
    L = result.summary["params"]["geometry"]["L"]
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    _add_map(plotter, mesh, field, law,
             title_text=f"{FIELD_STYLE.get(field, (0, 0, 0, field))[3]}   U/L = "
                        f"{mesh.field_data['U'][0] / L:.4g}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    plotter.close()
    return path


def render_block(frame, path, scalars: str = "von_mises", warp: float | None = None,
                 window_size=(900, 700)) -> Path:
    """Render the deformed block of one VTK frame off-screen to PNG.

    Parameters
    ----------
    frame : path or pyvista.UnstructuredGrid
        A ``block_NNNNN.vtu`` written by :mod:`skfric.vtk` (or the mesh read from it).
    path : path
        The ``.png`` to write.
    scalars : str
        Point or cell field to colour by (``von_mises``, ``displacement``, ``velocity``, ...).
    warp : float or None
        Displacement magnification; None scales the largest displacement to 5 % of the
        block's largest side (the real one is ~1e-2 of it and invisible).
    window_size : (int, int)

    Returns
    -------
    Path
    """
    pv = configure_offscreen()
    mesh = pv.read(str(frame)) if isinstance(frame, (str, Path)) else frame
    if "displacement" not in mesh.point_data:
        raise ValueError("frame has no 'displacement' point data (not a skfric block frame)")
    if scalars not in mesh.point_data and scalars not in mesh.cell_data:
        raise ValueError(f"scalars = {scalars!r} is not a field of the frame: "
                         f"{sorted(mesh.point_data.keys()) + sorted(mesh.cell_data.keys())}")
    u = np.asarray(mesh.point_data["displacement"])
    size = max(np.ptp(mesh.points, axis=0))
    umax = float(np.abs(u).max())
    if warp is None:
        warp = 0.05 * size / umax if umax > 0 else 1.0
    deformed = mesh.warp_by_vector("displacement", factor=warp)
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    plotter.set_background("white")
    plotter.add_mesh(deformed, scalars=scalars, cmap="viridis", show_edges=True,
                     edge_color="gray", line_width=0.3,
                     scalar_bar_args={"title": scalars, "vertical": True})
    plotter.add_mesh(mesh.extract_feature_edges(), color="black", line_width=1, opacity=0.3)
    plotter.add_text(f"displacement x {warp:.3g}", font_size=9, color="black")
    plotter.add_axes(color="black")
    plotter.view_isometric()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    plotter.close()
    return path


def _ratio_panel(result, U_now: float, size_px, dpi: int = 100) -> np.ndarray:
    """F_T/F_N against U with a marker at ``U_now``, as an RGB array (height, width, 3)."""
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    s = result.series
    H = result.summary["params"]["geometry"]["H"]
    fig = Figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(s["U"] / H, s["ratio"], lw=0.8, color="k")
    i = int(np.argmin(np.abs(s["U"] - U_now)))
    ax.plot([s["U"][i] / H], [s["ratio"][i]], "o", color="tab:red", ms=5)
    ax.axvline(U_now / H, color="tab:red", lw=0.5)
    ax.set_xlabel("U/H")
    ax.set_ylabel("F_T/F_N")
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return rgba[..., :3].copy()


def animate_interface(result, path, fields=("slip", "fric_over_p", "p"), every: int = 1,
                      fps: int = 10, panel_px=(360, 420), ratio_panel: bool = True) -> Path:
    """Animate the interface over a run's snapshots (the Supplementary Videos S1/S2).

    Each frame: ``F_T/F_N`` against ``U`` with the current ``U`` marked (left), then one
    pyvista map per field: (a) slip region, (b) ``sigma_fric/p`` (white where ``p = 0``),
    (c) ``p``, with fixed colour ranges over the whole animation.

    Parameters
    ----------
    result : skfric.results.Result
        With interface snapshots (e.g. ``skfric run --snapshot-u`` at every record of a cycle).
    path : path
        ``.gif`` (written with Pillow) or ``.mp4`` (needs ``imageio`` and ``imageio-ffmpeg``).
    fields : sequence of str
        Snapshot fields to map, one panel each.
    every : int
        Use every ``every``-th snapshot, ``>= 1``.
    fps : int
        Frames per second, ``>= 1``.
    panel_px : (int, int)
        Width and height of each panel in pixels.
    ratio_panel : bool
        Draw the ``F_T/F_N`` panel.

    Returns
    -------
    Path
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"path = {str(path)!r}: the suffix must be .gif or .mp4")
    count("every", every, 1)
    count("fps", fps, 1)
    snap = result.interface
    n = np.size(snap.get("U", []))
    if n == 0:
        raise ValueError("the result holds no interface snapshots (run with --snapshot-u)")
    for f in fields:
        if f not in snap:
            raise ValueError(f"fields: {f!r} is not a snapshot field")
    if suffix == ".mp4":
        try:  # checked before the rendering, which takes a while
            import importlib
            importlib.import_module("imageio.v2")
            importlib.import_module("imageio_ffmpeg")
        except ImportError as err:
            raise ValueError("path = .mp4 needs imageio and imageio-ffmpeg "
                             "(pip install imageio imageio-ffmpeg); use .gif otherwise") from err
    pv = configure_offscreen()
    law = result.summary["params"]["law"]
    frames_idx = list(range(0, n, every))
    plotter = pv.Plotter(off_screen=True, shape=(1, len(fields)),
                         window_size=[panel_px[0] * len(fields), panel_px[1]], border=False)
    meshes = []
    for j, field in enumerate(fields):
        plotter.subplot(0, j)
        mesh = interface_mesh(result, snapshot=frames_idx[0])
        title = FIELD_STYLE.get(field, (0, 0, 0, field))[3]
        # one colour range for the whole animation
        _add_map(plotter, mesh, field, law, values=np.asarray(snap[field], dtype=float),
                 title_text=f"({'abc'[j] if j < 3 else j}) {title}")
        meshes.append(mesh)
    images = []
    for k in frames_idx:
        for field, mesh in zip(fields, meshes):
            order = mesh.field_data["node_order"]
            mesh.cell_data[field] = np.asarray(snap[field][k], dtype=float)[order]
        plotter.render()
        img = np.asarray(plotter.screenshot(return_img=True))[..., :3]
        if ratio_panel:
            left = _ratio_panel(result, float(snap["U"][k]), (panel_px[0] + 80, img.shape[0]))
            h = min(left.shape[0], img.shape[0])
            img = np.concatenate([left[:h], img[:h]], axis=1)
        images.append(img)
    plotter.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        from PIL import Image
        pil = [Image.fromarray(im) for im in images]
        pil[0].save(path, save_all=True, append_images=pil[1:], duration=int(1000 / fps),
                    loop=0)
    else:
        import imageio.v2 as imageio
        imageio.mimsave(path, images, fps=fps)
    return path


__all__ = ["configure_offscreen", "interface_mesh", "render_interface", "render_block",
           "animate_interface", "FIELD_STYLE"]
