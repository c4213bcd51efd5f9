"""VTK time series of a run, written with meshio: ``.pvd`` collections of ``.vtu`` frames.

Two series, each a ParaView Data collection that pyvista (``pyvista.read``,
``pyvista.PVDReader``) and ParaView open directly:

* ``block.pvd`` -> ``block_NNNNN.vtu``: the tetrahedral block in its reference configuration
  with point data ``displacement`` and ``velocity`` (length, speed; ``warp_by_vector`` shows
  the deformed block) and cell data ``strain`` (9 components, the symmetric tensor
  ``eps = (grad u + grad u^T) / 2``, constant on each P1 tetrahedron), ``stress`` (the
  Kelvin-Voigt stress ``lambda tr(eps) I + 2 mu eps + eta2 tr(epsdot) I + eta1 epsdot``,
  stress units) and ``von_mises`` (stress units);
* ``interface.pvd`` -> ``interface_NNNNN.vtu``: the bottom face z = 0 as triangles (the
  bottom facets of the tetrahedra) with point data ``p`` (bottom pressure), ``sigma_fric``
  (``|t|``, the frictional stress), ``fric_over_p`` (``sigma_fric / p``; NaN where ``p = 0``,
  the lifted region), ``slip_speed``, ``slip`` (1 where the node slips faster than ``v_e``
  while in contact, else 0), ``traction`` (the frictional stress vector ``(t_x, t_y, 0)``),
  ``velocity`` and ``displacement``.

Nodal pressure and tractions are the contact loop's nodal forces divided by the node's
tributary area ``a_i = int phi_i dA``, so the linear interpolant integrates back to the
forces exactly: ``int p dA = sum_i N_i`` (the bottom reaction, ``F_N`` when quasi-static) and
``int t_y dA`` is the total friction force.

Each collection's time is the run's time ``t``; ``frames.csv`` beside them lists every frame's
index, ``t``, ``U`` and files. Frames are written by the observer :class:`VTKWriter`
(``Simulation.run(observers=[VTKWriter(folder, every=10)])``) or by :func:`write_frame`.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np
from skfem import Basis, ElementTetP1, ElementVector

from . import interface
from .files import write_atomic
from .params import count, real
from .interface import SCALAR_FIELDS

#: Point-data fields of the interface frames.
INTERFACE_FIELDS = SCALAR_FIELDS + ("traction", "velocity", "displacement")


def bottom_triangles(block) -> np.ndarray:
    """Triangles of the bottom face in the numbering of ``block.bottom_nodes``.

    Returns
    -------
    ndarray, shape (n_triangles, 3), int
        Each row: three positions into ``block.bottom_nodes`` (and into every interface
        field ``(n_bottom,)``).
    """
    mesh = block.mesh
    facets = mesh.facets[:, mesh.boundaries["bottom"]].T  # global node numbers
    local = np.full(block.n_nodes, -1, dtype=np.int64)
    local[block.bottom_nodes] = np.arange(block.bottom_nodes.size)
    tri = local[facets]
    if np.any(tri < 0):
        raise ValueError("a bottom facet has a node outside block.bottom_nodes")
    return tri


def gradient_basis(block) -> Basis:
    """The P1 vector basis of the block with one quadrature point per tetrahedron.

    A P1 field's gradient is constant on each tetrahedron, so one point gives it exactly.
    """
    return Basis(block.mesh, ElementVector(ElementTetP1()), intorder=1)


def cell_strain(block, dofval: np.ndarray, basis: Basis | None = None) -> np.ndarray:
    """Symmetric gradient of a P1 vector field, one tensor per tetrahedron.

    Parameters
    ----------
    block : skfric.mesh.BlockMesh
    dofval : ndarray, shape (ndof,)
        Interleaved nodal vector (x, y, z per node): a displacement gives the strain
        (dimensionless), a velocity the strain rate (1 / time).
    basis : skfem.Basis, optional
        :func:`gradient_basis` of ``block``, built once for many frames.

    Returns
    -------
    ndarray, shape (nelem, 3, 3)
    """
    if dofval.shape != (block.n_dofs,):
        raise ValueError(f"dofval has shape {dofval.shape}, expected ({block.n_dofs},)")
    basis = gradient_basis(block) if basis is None else basis
    # grad[i, j, e, 0] = d f_i / d x_j in tetrahedron e
    grad = basis.interpolate(dofval).grad[:, :, :, 0].transpose(2, 0, 1)
    return 0.5 * (grad + grad.transpose(0, 2, 1))


def cell_stress(strain: np.ndarray, strain_rate: np.ndarray, material) -> np.ndarray:
    """Kelvin-Voigt stress ``sigma_E + sigma_V`` of the paper's Methods (stress units).

    ``sigma = lambda tr(eps) I + 2 mu eps + eta2 tr(epsdot) I + eta1 epsdot``.

    Parameters
    ----------
    strain, strain_rate : ndarray, shape (nelem, 3, 3)
    material : skfric.params.Material
    """
    lam, mu = material.lame
    eta1, eta2 = material.eta1, material.eta2
    eye = np.eye(3)
    tr = np.trace(strain, axis1=1, axis2=2)[:, None, None]
    trd = np.trace(strain_rate, axis1=1, axis2=2)[:, None, None]
    return lam * tr * eye + 2 * mu * strain + eta2 * trd * eye + eta1 * strain_rate


def von_mises(stress: np.ndarray) -> np.ndarray:
    """``sqrt(3/2 s:s)`` with ``s`` the deviatoric stress, shape (nelem,)."""
    dev = stress - np.trace(stress, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3
    return np.sqrt(1.5 * np.einsum("eij,eij->e", dev, dev))


def interface_fields(block, loop, slip_threshold: float) -> dict[str, np.ndarray]:
    """The interface point data of one frame (see the module docstring).

    The fields of :func:`skfric.interface.interface_fields`, written as VTK holds them:
    ``traction`` as the 3-vector ``(t_x, t_y, 0)`` and ``slip`` as 0 or 1.

    Parameters
    ----------
    block : skfric.mesh.BlockMesh
    loop : skfric.stepping.ContactLoop
        Or any object with ``u``, ``v`` (ndof,), ``normal``, ``speed`` (n_bottom,) and
        ``traction`` (n_bottom, 2).
    slip_threshold : float
        A node in contact slips when its speed exceeds this (``v_e``, speed units).
    """
    fields = interface.interface_fields(loop, block.bottom_area, block.bottom_nodes,
                                        slip_threshold)
    t3 = np.zeros((block.bottom_nodes.size, 3))
    t3[:, :2] = fields["traction"]
    fields["traction"] = t3
    fields["slip"] = fields["slip"].astype(np.uint8)
    return fields


class _Frames:
    """Geometry shared by all frames of one block (computed once)."""

    def __init__(self, block, material):
        self.block = block
        self.material = material
        self.points = block.mesh.p.T.copy()
        self.tets = block.mesh.t.T.copy()
        self.basis = gradient_basis(block)
        self.bottom_points = self.points[block.bottom_nodes]
        self.triangles = bottom_triangles(block)

    def block_mesh(self, u, v) -> meshio.Mesh:
        eps = cell_strain(self.block, u, self.basis)
        rate = cell_strain(self.block, v, self.basis)
        sigma = cell_stress(eps, rate, self.material)
        return meshio.Mesh(
            self.points, [("tetra", self.tets)],
            point_data={"displacement": u.reshape(-1, 3), "velocity": v.reshape(-1, 3)},
            cell_data={"strain": [eps.reshape(-1, 9)], "stress": [sigma.reshape(-1, 9)],
                       "von_mises": [von_mises(sigma)]})

    def interface_mesh(self, fields) -> meshio.Mesh:
        return meshio.Mesh(self.bottom_points, [("triangle", self.triangles)],
                           point_data=dict(fields))


def write_pvd(path, entries) -> Path:
    """Write a ParaView Data collection.

    Parameters
    ----------
    path : path
        The ``.pvd`` file.
    entries : iterable of (float, str)
        ``(time, file name relative to the .pvd's folder)``.
    """
    path = Path(path)
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for time, name in entries:
        lines.append(f'    <DataSet timestep="{float(time)!r}" group="" part="0" '
                     f"file={quoteattr(str(name))}/>")
    lines += ["  </Collection>", "</VTKFile>", ""]
    return write_atomic(path, lambda tmp: tmp.write_text("\n".join(lines)))


class VTKWriter:
    """Observer that writes VTK frames of a run (see the module docstring).

    Parameters
    ----------
    folder : path
        Output folder (created); holds ``block.pvd``, ``interface.pvd``, the ``.vtu`` frames
        and ``frames.csv``.
    every : int
        Write a frame every ``every``-th record of the loading stage (``>= 1``); the
        records are ``record_du`` apart in ``U``.
    block : bool
        Write the 3D block frames (about 20x larger than the interface frames).
    interface : bool
        Write the interface frames.
    block_every : int or None
        Write the block only every ``block_every``-th frame (None: every frame).

    Notes
    -----
    The frames follow the run's record count, which a checkpoint restores, so a resumed run
    (``Simulation.resume``) continues the series of the run it resumes: its frames keep
    their numbers and times, the frames that run wrote after its checkpoint are kept (the
    resumed run repeats those records exactly) and new frames are numbered on. A new run
    instead starts the series afresh and removes an earlier series in ``folder``, so no
    orphan frames remain.

    Examples
    --------
    >>> sim = Simulation(params)                                     # doctest: +SKIP
    >>> sim.run(out="runs/a", observers=[VTKWriter("runs/a/vtk", every=20)])  # doctest: +SKIP
    """

    def __init__(self, folder, every: int = 1, block: bool = True, interface: bool = True,
                 block_every: int | None = None):
        every = count("every", every, 1)
        block_every = count("block_every", block_every, 1, none=True)
        if not (block or interface):
            raise ValueError("block = interface = False: nothing to write")
        self.folder = Path(folder)
        self.every = int(every)
        self.block_every = 1 if block_every is None else int(block_every)
        self.write_block = bool(block)
        self.write_interface = bool(interface)
        self.frames = 0
        self._geometry = None
        self._entries: dict[str, list] = {"block": [], "interface": []}
        self._index: list[str] = []
        self._t_written = -math.inf  # time of the newest frame already in the series

    def __call__(self, sim) -> None:
        if self._geometry is None:
            self._start(sim)
        # the loading stage's record count (a checkpoint restores it) sets the cadence
        record = len(sim.recorder.rows) - 1
        if (record - 1) % self.every or sim.loop.t <= self._t_written:
            return
        self.write(sim.loop, sim.recorder.slip_threshold)

    def _start(self, sim) -> None:
        """Continue the series of a resumed run, or start a new one."""
        self.folder.mkdir(parents=True, exist_ok=True)
        self._geometry = _Frames(sim.block, sim.params.material)
        if sim.resumed_from is not None and (self.folder / "frames.csv").exists():
            index = read_index(self.folder)
            for k, t in enumerate(index["t"].tolist()):
                names = {s: index[s][k] for s in ("block", "interface") if index[s][k]}
                for series, name in names.items():
                    self._entries[series].append((t, name))
                self._index.append(f"{index['frame'][k]},{t!r},{float(index['U'][k])!r},"
                                   f"{names.get('block', '')},{names.get('interface', '')}")
            if index["frame"].size:
                self.frames = int(index["frame"].max()) + 1
                self._t_written = float(index["t"].max())
            return
        for pattern in ("frames.csv", "block.pvd", "interface.pvd", "block_*.vtu",
                        "interface_*.vtu"):
            for old in self.folder.glob(pattern):
                old.unlink()

    def write(self, loop, slip_threshold: float) -> None:
        """Write one frame of ``loop``'s current state (and update the collections)."""
        geo = self._geometry
        k = self.frames
        names = {}
        if self.write_block and k % self.block_every == 0:
            names["block"] = f"block_{k:05d}.vtu"
            meshio.write(self.folder / names["block"], geo.block_mesh(loop.u, loop.v),
                         binary=True)
        if self.write_interface:
            names["interface"] = f"interface_{k:05d}.vtu"
            fields = interface_fields(geo.block, loop, slip_threshold)
            meshio.write(self.folder / names["interface"], geo.interface_mesh(fields),
                         binary=True)
        for series, name in names.items():
            self._entries[series].append((loop.t, name))
            write_pvd(self.folder / f"{series}.pvd", self._entries[series])
        self._index.append(f"{k},{float(loop.t)!r},{float(loop.rod_displacement)!r},"
                           f"{names.get('block', '')},{names.get('interface', '')}")
        text = "frame,t,U,block,interface\n" + "\n".join(self._index) + "\n"
        write_atomic(self.folder / "frames.csv", lambda tmp: tmp.write_text(text))
        self.frames += 1
        self._t_written = float(loop.t)


class _State:
    """A frame's state for :func:`write_frames` (the attributes a ContactLoop offers)."""

    def __init__(self, u, v, normal, traction, speed, t, U):
        self.u, self.v = np.asarray(u, float), np.asarray(v, float)
        self.normal, self.traction = np.asarray(normal, float), np.asarray(traction, float)
        self.speed = np.asarray(speed, float)
        self.t = float(t)
        self.rod_displacement = float(U)


def write_frames(folder, block, material, frames, slip_threshold: float,
                 block_frames: bool = True) -> Path:
    """Write a VTK time series from states held in memory.

    Parameters
    ----------
    folder : path
    block : skfric.mesh.BlockMesh
    material : skfric.params.Material
    frames : iterable of dict
        Each with ``u``, ``v`` (ndof,), ``normal``, ``speed`` (n_bottom,), ``traction``
        (n_bottom, 2) in force units, ``t`` (time) and ``U`` (length).
    slip_threshold : float
        ``v_e`` (speed units).
    block_frames : bool
        Also write the 3D block.

    Returns
    -------
    Path
        ``folder``.
    """
    real("slip_threshold", slip_threshold, low=0.0)
    writer = VTKWriter(folder, block=block_frames)
    writer.folder.mkdir(parents=True, exist_ok=True)
    writer._geometry = _Frames(block, material)
    for f in frames:
        writer.write(_State(f["u"], f["v"], f["normal"], f["traction"], f["speed"],
                            f["t"], f["U"]), slip_threshold)
    return writer.folder


def read_index(folder) -> dict[str, np.ndarray]:
    """``frames.csv`` of a VTK folder: ``frame``, ``t``, ``U`` arrays and the file names."""
    path = Path(folder) / "frames.csv"
    if not path.exists():
        raise ValueError(f"folder = {str(folder)!r} holds no frames.csv (not a VTK series)")
    rows = [line.split(",") for line in path.read_text().splitlines()[1:] if line]
    return {"frame": np.array([int(r[0]) for r in rows], dtype=np.int64),
            "t": np.array([float(r[1]) for r in rows]), "U": np.array([float(r[2]) for r in rows]),
            "block": [r[3] for r in rows], "interface": [r[4] for r in rows]}


def read_interface_series(folder) -> dict[str, np.ndarray]:
    """Read the interface frames back into snapshot arrays (as in ``interface.npz``).

    Returns
    -------
    dict
        ``x``, ``y`` (n_bottom,), ``U``, ``t`` (n_frames,) and each scalar field of
        :data:`INTERFACE_FIELDS` as ``(n_frames, n_bottom)`` (``slip`` as bool).
    """
    index = read_index(folder)
    keep = [i for i, name in enumerate(index["interface"]) if name]
    out: dict[str, list] = {k: [] for k in interface.SNAPSHOT_FIELDS}
    points = None
    for i in keep:
        m = meshio.read(Path(folder) / index["interface"][i])
        points = m.points
        for k in SCALAR_FIELDS:
            out[k].append(m.point_data[k])
        out["slip"][-1] = out["slip"][-1].astype(bool)  # written as 0 or 1
        out["vx"].append(m.point_data["velocity"][:, 0])
        out["vy"].append(m.point_data["velocity"][:, 1])
    if points is None:
        raise ValueError(f"folder = {str(folder)!r} holds no interface frames")
    res = {k: np.array(v) for k, v in out.items()}
    res.update(x=points[:, 0].copy(), y=points[:, 1].copy(), U=index["U"][keep],
               t=index["t"][keep])
    return res


__all__ = ["VTKWriter", "write_frames", "write_pvd", "read_index", "read_interface_series",
           "bottom_triangles", "gradient_basis", "cell_strain", "cell_stress", "von_mises", "interface_fields",
           "INTERFACE_FIELDS"]
