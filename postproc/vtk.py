"""ParaView-ready VTK time series of a run: particles, force network, crowns and walls.

``postproc vtk RUN_DIR --out VTK_DIR [--stride K] [--ascii]`` writes, in one streamed pass over
the dumps (one frame in memory, the project's :class:`~postproc.analysis.base.Runner` and
:class:`~postproc.state.FrameState`):

* ``particles_<step>.vtp`` -- one vertex per particle (centre, z = 0). Point data:

  ====================  =====  ============================================================
  array                 unit   meaning
  ====================  =====  ============================================================
  ``radius``            m      radius (also the active scalars: drives the Glyph filter)
  ``id``, ``type``      -      particle id; type 1 grain, 2 projectile
  ``mass``              kg     mass
  ``velocity``          m/s    (vx, vy, 0)
  ``speed``             m/s    |v|
  ``omega``             rad/s  (0, 0, omegaz)
  ``ek``                J      1/2 m v^2 + 1/2 I w^2, I = 2/5 m r^2 (``FrameState.ek_parts``)
  ``crown``             -      crown of the centre; -1 projectile, -2 beyond the last crown
  ``max_fn``            N      largest grain-grain Fn of the grain (0 without contact, and
                               for the projectile); the force that defines ``loaded``
  ``n_contacts``        -      grain-grain contacts of the grain (projectile and wall
                               contacts are not counted)
  ``loaded``            -      0 weakly loaded grain (has contacts, max_fn <= mean_fn),
                               1 strongly loaded (max_fn > mean_fn), 2 rattler (no
                               grain-grain contact; weakly loaded in the tables), -1 projectile;
                               from grain-grain contacts only: a grain touching only the
                               projectile is a rattler here (see the next two arrays)
  ``n_projectile_contacts`` -  contacts with the projectile (the projectile: grains it touches)
  ``max_fn_projectile`` N      largest Fn of those contacts (0 without)
  ====================  =====  ============================================================

* ``contacts_<step>.vtp`` -- the particle centres as points and one line cell per touching
  contact (delta > 0, grain-grain and projectile-grain), from centre to centre. Cell data:
  ``fn``, ``ft`` [N], ``delta`` [m], ``class`` (1 strong: Fn > mean_fn of the grain-grain
  contacts; 0 weak; -1 projectile contact, not classified), ``crown`` (of the contact point
  x1 + (r1 - delta/2) n; -2 beyond), ``new`` (1: the pair did not touch in the *previous
  dump frame* -- also with ``--stride`` the comparison is with the dump frame just before,
  which is parsed for that; 0 for every contact of the very first dump frame, which has no
  previous frame), ``projectile`` (1: the contact involves the projectile).
* ``crowns.vtp`` -- closed outlines of the half-annuli k w <= d < (k + 1) w (lower half, the
  sample side) around the impact point, clipped to the sample extent; cell data ``crown``,
  ``r_inner``, ``r_outer`` [m].
* ``walls.vtp`` -- one line cell per active wall (run.json wall_ylo / wall_xlo / wall_xhi with
  WALL_BOTTOM / WALL_SIDES); cell data ``wall`` 0 bottom, 1 left, 2 right
  (:mod:`postproc.walls` codes).
* ``particles.pvd``, ``contacts.pvd`` -- collections; ``timestep`` = step * dt in seconds from
  the release (step 0).

Every frame file carries field data ``time`` [s], ``step`` and ``mean_fn`` [N]. Encoding: VTK
XML appended raw binary, zlib-compressed (``--ascii``: XML ASCII). All files are written to a
temporary name in the output folder and renamed. Files of the same patterns that this pass did
not write (an earlier pass with another stride) are removed at the end.

ParaView: ``workflows/scripts/paraview_view.py`` (pvpython) sets the view up and saves a
screenshot; by hand (ParaView 5.11, README "ParaView and pictures"): open ``particles.pvd`` and
``contacts.pvd`` (and the two static files). Particles as spheres: Glyph filter, Glyph Type =
Sphere (Radius 1 -- ParaView's default sphere source has Radius 0.5 -- and Theta/Phi Resolution
32/16, round), Orientation Array = No orientation array, Scale Array = radius, Scale Factor =
1, Glyph Mode = All Points; colour by ``speed`` or ``ek``, translucent. Force chains: the lines
join centres at z = 0, inside the spheres: Transform them (Translate z 0.5 m) or make the
spheres translucent; colour by ``fn`` (cell data); the strong network is a Threshold on
``class`` with Lower and Upper Threshold 1.
"""

from __future__ import annotations

import logging
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np
import pandas as pd

from postproc.analysis.base import AnalysisBase, Results, Runner
from postproc.io.atomic import atomic_write, atomic_write_text
from postproc.run import Run
from postproc.state import FrameState

log = logging.getLogger(__name__)

#: ``loaded`` codes of the particle files
LOADED_WEAK, LOADED_STRONG, LOADED_RATTLER, LOADED_PROJECTILE = 0, 1, 2, -1
#: ``class`` codes of the contact files
CLASS_WEAK, CLASS_STRONG, CLASS_PROJECTILE = 0, 1, -1

_FRAME_FILE = re.compile(r"^(particles|contacts)_\d+\.vtp$")


# ---------------------------------------------------------------------------- writing helpers
def write_polydata(poly, path: Path, binary: bool = True) -> Path:
    """Write a vtkPolyData (or pyvista.PolyData) to ``path`` (.vtp) atomically.

    Binary: appended raw data, zlib-compressed. ASCII: XML ASCII.
    """
    import vtk

    def write(tmp: str) -> None:
        writer = vtk.vtkXMLPolyDataWriter()
        writer.SetFileName(tmp)
        writer.SetInputData(poly)
        if binary:
            writer.SetDataModeToAppended()
            writer.EncodeAppendedDataOff()
            writer.SetCompressorTypeToZLib()
        else:
            writer.SetDataModeToAscii()
            writer.SetCompressorTypeToNone()
        if writer.Write() != 1:
            raise OSError(f"{path}: VTK writer failed")

    return atomic_write(Path(path), write)


def write_pvd(path: Path, entries: Sequence[tuple[float, str]]) -> Path:
    """Write a ParaView collection ``path`` listing ``(time in s, file name)`` atomically."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for time, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(time)), group="", part="0", file=name)
    ET.indent(root)
    return atomic_write_text(Path(path), '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")


def read_pvd(path: Path) -> list[tuple[float, str]]:
    """``(time, file)`` entries of a .pvd collection."""
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def _field(poly, name: str, values) -> None:
    poly.field_data[name] = np.atleast_1d(np.asarray(values))


# ---------------------------------------------------------------------------- frame -> polydata
def particle_arrays(s: FrameState) -> dict[str, np.ndarray]:
    """Point arrays of one frame (see the module table), each of length n particles."""
    p = s.p
    n = len(p)
    trans, rot = s.ek_parts
    zeros = np.zeros(n)
    grain = s.is_grain
    nc = s.n_contacts_per_particle
    loaded = np.full(n, LOADED_WEAK, dtype=np.int8)
    loaded[s.strongly_loaded] = LOADED_STRONG
    loaded[grain & (nc == 0)] = LOADED_RATTLER
    loaded[~grain] = LOADED_PROJECTILE
    n_proj, fn_proj = projectile_contacts(s)
    return {
        "radius": p.radius,
        "id": p.id.astype(np.int64),
        "type": p.type.astype(np.int32),
        "mass": p.mass,
        "velocity": np.column_stack([p.vx, p.vy, zeros]),
        "speed": np.hypot(p.vx, p.vy),
        "omega": np.column_stack([zeros, zeros, p.omegaz]),
        "ek": trans + rot,
        "crown": s.particle_crown.astype(np.int32),
        "max_fn": s.max_fn_per_particle,
        "n_contacts": nc.astype(np.int32),
        "loaded": loaded,
        "n_projectile_contacts": n_proj,
        "max_fn_projectile": fn_proj,
    }


def projectile_contacts(s: FrameState) -> tuple[np.ndarray, np.ndarray]:
    """Per particle: touching contacts with the projectile (for the projectile: grains touching
    it), int32; and the largest Fn [N] of those contacts (0 without). ``n_contacts``, ``max_fn``
    and ``loaded`` count grain-grain contacts only: these arrays show what they leave out."""
    n = len(s.p)
    i, j = s.rows
    proj = ~(s.is_grain[i] & s.is_grain[j])
    count = (np.bincount(i[proj], minlength=n) + np.bincount(j[proj], minlength=n)).astype(np.int32)
    fn = np.zeros(n)
    if proj.any():
        f = np.asarray(s.geometry["fn"])[proj]
        np.maximum.at(fn, i[proj], f)
        np.maximum.at(fn, j[proj], f)
    return count, fn


def particles_polydata(s: FrameState, time: float):
    """pyvista.PolyData: one vertex per particle, point data of :func:`particle_arrays`."""
    import pyvista as pv

    p = s.p
    points = np.column_stack([p.x, p.y, np.zeros(len(p))])
    poly = pv.PolyData(points)  # one vertex cell per point
    for name, values in particle_arrays(s).items():
        poly.point_data[name] = values
    poly.point_data.active_scalars_name = "radius"
    _field(poly, "time", time)
    _field(poly, "step", np.int64(s.step))
    _field(poly, "mean_fn", s.mean_fn)
    return poly


def contact_arrays(s: FrameState, prev_keys: np.ndarray | None) -> dict[str, np.ndarray]:
    """Cell arrays of the touching contacts of one frame, each of length m contacts.

    ``prev_keys``: sorted pair keys of the touching contacts of the previous dump frame (None:
    no previous frame, ``new`` = 0).
    """
    g = s.geometry
    m = len(s.c)
    i, j = s.rows
    proj = ~(s.is_grain[i] & s.is_grain[j])
    cls = np.where(s.is_strong, CLASS_STRONG, CLASS_WEAK).astype(np.int8)
    cls[proj] = CLASS_PROJECTILE
    if prev_keys is None or m == 0:
        new = np.zeros(m, dtype=np.int8)
    else:
        new = (~np.isin(s.c.keys, prev_keys, assume_unique=False)).astype(np.int8)
    return {
        "fn": g["fn"], "ft": g["ft"], "delta": s.c.delta,
        "class": cls, "crown": s.contact_crown.astype(np.int32), "new": new,
        "projectile": proj.astype(np.int8),
        "id1": s.c.id1.astype(np.int64), "id2": s.c.id2.astype(np.int64),
    }


def contacts_polydata(s: FrameState, time: float, prev_keys: np.ndarray | None):
    """pyvista.PolyData: particle centres as points, one line cell per touching contact."""
    import pyvista as pv

    p = s.p
    points = np.column_stack([p.x, p.y, np.zeros(len(p))])
    i, j = s.rows
    m = len(s.c)
    lines = np.column_stack([np.full(m, 2, dtype=np.int64), i, j]).ravel()
    poly = pv.PolyData()
    poly.points = points  # no vertex cells: the cells are the contacts only
    if m:
        poly.lines = lines
    for name, values in contact_arrays(s, prev_keys).items():
        poly.cell_data[name] = values
    _field(poly, "time", time)
    _field(poly, "step", np.int64(s.step))
    _field(poly, "mean_fn", s.mean_fn)
    return poly


def touching_keys(s: FrameState) -> np.ndarray:
    """Sorted unique pair keys of all touching contacts of a frame."""
    return np.unique(s.c.keys)


# ---------------------------------------------------------------------------- static geometry
def sample_extent(ctx: Run) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of the sample: the active walls, else the grains' discs at
    release; ymax is at least the impact point."""
    p = ctx.release.p if ctx.release is not None else None
    if p is not None and len(p):
        g = ~p.is_projectile
        xmin, xmax = float((p.x - p.radius)[g].min()), float((p.x + p.radius)[g].max())
        ymin, ymax = float((p.y - p.radius)[g].min()), float((p.y + p.radius)[g].max())
    else:
        xmin = xmax = ctx.impact.x
        ymin = ymax = ctx.impact.y
    w = ctx.walls  # active walls bound the sample (grains may overlap them slightly)
    if w.left is not None:
        xmin = w.left
    if w.right is not None:
        xmax = w.right
    if w.bottom is not None:
        ymin = w.bottom
    return xmin, xmax, ymin, max(ymax, ctx.impact.y)


def _clip_polygon(poly: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Sutherland-Hodgman clip of polygon ``poly`` (k, 2) to an axis-aligned box."""
    xmin, xmax, ymin, ymax = box
    planes = ((0, xmin, 1), (0, xmax, -1), (1, ymin, 1), (1, ymax, -1))
    out = poly
    for axis, value, sign in planes:
        if len(out) == 0:
            break
        inside = sign * (out[:, axis] - value) >= 0
        nxt = np.roll(out, -1, axis=0)
        ninside = np.roll(inside, -1)
        res = []
        for a, b, ia, ib in zip(out, nxt, inside, ninside):
            if ia:
                res.append(a)
            if ia != ib:
                t = (value - a[axis]) / (b[axis] - a[axis])
                res.append(a + t * (b - a))
        out = np.asarray(res).reshape(-1, 2)
    return out


def crowns_polydata(ctx: Run, resolution: int = 180):
    """pyvista.PolyData of the crown outlines (closed polylines), clipped to the sample."""
    import pyvista as pv

    cr = ctx.crowns
    cx, cy = cr.centre.x, cr.centre.y
    xmin, xmax, ymin, ymax = sample_extent(ctx)
    box = (xmin, xmax, ymin, min(ymax, cy))  # the half-annuli below the impact point
    theta = np.linspace(np.pi, 2 * np.pi, resolution + 1)
    points, lines, k_out, r_in, r_out = [], [], [], [], []
    npts = 0
    for k in range(cr.n):
        ri, ro = k * cr.width, (k + 1) * cr.width
        outer = np.column_stack([cx + ro * np.cos(theta), cy + ro * np.sin(theta)])
        inner = (np.column_stack([cx + ri * np.cos(theta[::-1]), cy + ri * np.sin(theta[::-1])])
                 if ri > 0 else np.array([[cx, cy]]))
        ring = _clip_polygon(np.vstack([outer, inner]), box)
        if len(ring) < 3:
            continue
        points.append(np.column_stack([ring, np.zeros(len(ring))]))
        ids = np.arange(npts, npts + len(ring))
        lines.append(np.concatenate([[len(ring) + 1], ids, [ids[0]]]))
        npts += len(ring)
        k_out.append(k)
        r_in.append(ri)
        r_out.append(ro)
    if not points:
        return pv.PolyData()
    poly = pv.PolyData(np.vstack(points), lines=np.concatenate(lines).astype(np.int64))
    poly.cell_data["crown"] = np.asarray(k_out, dtype=np.int32)
    poly.cell_data["r_inner"] = np.asarray(r_in)
    poly.cell_data["r_outer"] = np.asarray(r_out)
    _field(poly, "impact_point", np.array([cx, cy, 0.0]))
    _field(poly, "crown_width", cr.width)
    return poly


def walls_polydata(ctx: Run):
    """pyvista.PolyData: one line per active wall; cell data ``wall`` (0 bottom, 1 left, 2 right)."""
    import pyvista as pv

    from postproc.walls import BOTTOM, LEFT, RIGHT

    xmin, xmax, ymin, ymax = sample_extent(ctx)
    w = ctx.walls
    top = ymax + 0.25 * (ymax - ymin)  # side walls drawn a bit above the sample
    segs, codes = [], []
    if w.bottom is not None:
        segs.append(((xmin, w.bottom), (xmax, w.bottom)))
        codes.append(BOTTOM)
    if w.left is not None:
        segs.append(((w.left, ymin), (w.left, top)))
        codes.append(LEFT)
    if w.right is not None:
        segs.append(((w.right, ymin), (w.right, top)))
        codes.append(RIGHT)
    if not segs:
        return pv.PolyData()
    pts = np.array([[x, y, 0.0] for seg in segs for (x, y) in seg])
    lines = np.array([[2, 2 * k, 2 * k + 1] for k in range(len(segs))], dtype=np.int64).ravel()
    poly = pv.PolyData(pts, lines=lines)
    poly.cell_data["wall"] = np.asarray(codes, dtype=np.int32)
    return poly


# ---------------------------------------------------------------------------- the writer
class VtkWriter(AnalysisBase, register=False):
    """Analysis-like writer: ``prepare`` / ``single_frame`` / ``conclude`` fed by the Runner.

    Parameters
    ----------
    out_dir : Path
    all_steps : numpy.ndarray
        Steps of every particle dump frame (the reader's ``steps``).
    stride : int
        Write frames ``all_steps[::stride]``.
    binary : bool
        Appended zlib-compressed binary (default) or ASCII.

    The states fed may be all frames or only the needed ones (:func:`needed_frames`: the
    written frames and the frame before each, for the ``new`` flag). ``results.files``
    lists the written frames (step, time, particles file, contacts file).
    """

    name = "vtk"

    def __init__(self, out_dir: Path, all_steps: np.ndarray, stride: int = 1,
                 binary: bool = True) -> None:
        super().__init__()
        if stride < 1:
            raise ValueError(f"stride must be >= 1, got {stride}")
        self.out_dir = Path(out_dir)
        self.all_steps = np.asarray(all_steps, dtype=np.int64)
        self.stride = int(stride)
        self.binary = binary
        width = max(6, len(str(int(self.all_steps.max())))) if self.all_steps.size else 6
        self._fmt = f"{{:0{width}d}}"

    def file_names(self, step: int) -> tuple[str, str]:
        s = self._fmt.format(int(step))
        return f"particles_{s}.vtp", f"contacts_{s}.vtp"

    def _prepare(self, context: Run) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._index = {int(s): k for k, s in enumerate(self.all_steps)}
        self._write = set(int(s) for s in self.all_steps[:: self.stride])
        self._prev: tuple[int, np.ndarray] | None = None  # (frame index, keys)
        self._rows: list[dict] = []
        write_polydata(crowns_polydata(context), self.out_dir / "crowns.vtp", self.binary)
        write_polydata(walls_polydata(context), self.out_dir / "walls.vtp", self.binary)

    def single_frame(self, state: FrameState) -> None:  # no per-crown rows: override directly
        k = self._index[int(state.step)]
        if int(state.step) in self._write:
            prev = self._prev[1] if self._prev is not None and self._prev[0] == k - 1 else None
            if prev is None and k > 0:
                raise RuntimeError(f"step {state.step}: the previous dump frame was not fed "
                                   "(use needed_frames)")
            time = int(state.step) * self.context.dt
            pname, cname = self.file_names(state.step)
            write_polydata(particles_polydata(state, time), self.out_dir / pname, self.binary)
            write_polydata(contacts_polydata(state, time, prev), self.out_dir / cname,
                           self.binary)
            self._rows.append({"step": int(state.step), "time": time, "particles": pname,
                               "contacts": cname, "n_particles": len(state.p),
                               "n_contacts": len(state.c)})
        self._prev = (k, touching_keys(state))

    def _conclude(self, results: Results) -> None:
        files = pd.DataFrame(self._rows, columns=["step", "time", "particles", "contacts",
                                                  "n_particles", "n_contacts"])
        write_pvd(self.out_dir / "particles.pvd", list(zip(files.time, files.particles)))
        write_pvd(self.out_dir / "contacts.pvd", list(zip(files.time, files.contacts)))
        keep = set(files.particles) | set(files.contacts)
        for path in self.out_dir.iterdir():
            if _FRAME_FILE.match(path.name) and path.name not in keep:
                path.unlink()  # stale frame of an earlier pass (other stride)
        results.files = files


# ---------------------------------------------------------------------------- streaming
def needed_frames(n_frames: int, stride: int) -> np.ndarray:
    """Frame indices to parse for ``stride``: every written frame and the one before it."""
    written = np.arange(0, n_frames, stride)
    return np.unique(np.concatenate([written, written[written > 0] - 1]))


def write_vtk(run_dir: Path, out_dir: Path, stride: int = 1, binary: bool = True,
              crown_width_rm: float | None = None, allow_truncated: bool = False,
              progress: Callable[[Iterable, int], Iterable] | None = None) -> pd.DataFrame:
    """Write the VTK time series of a run folder (see the module docstring).

    Returns
    -------
    pandas.DataFrame
        The written frames: step, time [s], particles and contacts file names, counts.
    """
    run = Run.open(Path(run_dir), crown_width_rm, allow_truncated)
    if not run.has_frames:
        raise FileNotFoundError(f"{run_dir}: no particles.dump (DUMP_PARTICLES = 0?)")
    writer = VtkWriter(Path(out_dir), run.steps, stride, binary)
    indices = needed_frames(run.n_frames, stride)
    wrap = None if progress is None else (lambda it: progress(it, len(indices)))
    Runner([writer], progress=wrap).run(run.frames(indices), run)
    files = writer.results.files
    log.info("wrote %d frames (stride %d) in %s", len(files), stride, out_dir)
    return files
