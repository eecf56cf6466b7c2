"""VTK time series and pictures of a real small LIGGGHTS impact (conftest ``impact_40x20``).

Every written file is read back twice, with pyvista/VTK and with :func:`read_vtp`, a small
reader written here from the VTK XML file-format specification (raw appended with zlib blocks,
or ASCII), independent of VTK -- meshio 5.3.5 has no reader for XML PolyData (.vtp), only for
.vtu -- and compared with the dumps (counts, positions, contact sets) and with the tables of
``postproc analyse`` (crown kinetic energy, strong contacts, loaded grains, creations).
"""

from __future__ import annotations

import json
import os
import shutil
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import pyvista as pv

from postproc.cli import main
from postproc.frames import pair_keys
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpReader
from postproc.io.runinfo import write_run_json
from postproc.pipeline import analyse
from postproc.vtk import read_pvd, write_vtk

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

PCOL = {c.name: i for i, c in enumerate(PARTICLE_COLUMNS)}
CCOL = {c.name: i for i, c in enumerate(CONTACT_COLUMNS)}


@pytest.fixture(scope="module")
def run(impact_40x20: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """A private copy of the small impact with run.json, its tables and a stride-1 VTK folder."""
    base = tmp_path_factory.mktemp("vtk")
    run_dir = base / "impact"
    shutil.copytree(impact_40x20, run_dir)
    if not (run_dir / "run.json").is_file():
        write_run_json(run_dir)
    tables = base / "tables"
    analyse(run_dir, tables)
    vtk_dir = base / "vtk"
    files = write_vtk(run_dir, vtk_dir)
    info = json.loads((run_dir / "run.json").read_text())
    preader = DumpReader(run_dir / "particles.dump", PARTICLE_COLUMNS)
    creader = DumpReader(run_dir / "contacts.dump", CONTACT_COLUMNS)
    return {"run_dir": run_dir, "tables": tables, "vtk": vtk_dir, "files": files,
            "dt": float(info["dt"]), "params": info["params"], "p": preader, "c": creader,
            "base": base}


_VTK_TYPES = {"Float64": "<f8", "Float32": "<f4", "Int64": "<i8", "Int32": "<i4", "Int8": "<i1",
              "UInt8": "<u1", "UInt32": "<u4", "UInt64": "<u8"}


def read_vtp(path: Path) -> dict:
    """Independent reader of a VTK XML PolyData file (header_type UInt32, raw appended or ascii).

    Returns points (n, 3), point_data, cell_data, field_data (name -> array), lines (m, 2) and
    the counts of the Piece element.
    """
    blob = Path(path).read_bytes()
    cut = blob.find(b"<AppendedData")
    if cut >= 0:
        root = ET.fromstring(blob[:cut] + b"</VTKFile>")
        start = blob.index(b"_", cut) + 1
        appended = blob[start:]
    else:
        root = ET.fromstring(blob)
        appended = b""
    assert root.get("type") == "PolyData" and root.get("header_type") in (None, "UInt32")
    compressed = root.get("compressor") == "vtkZLibDataCompressor"

    def array(el: ET.Element) -> np.ndarray:
        dtype = np.dtype(_VTK_TYPES[el.get("type")])
        ncomp = int(el.get("NumberOfComponents", "1"))
        if el.get("format") == "ascii":
            values = np.array((el.text or "").split(), dtype=dtype)
        else:
            assert el.get("format") == "appended"
            off = int(el.get("offset"))
            if compressed:  # [n blocks, block size, last block size, n compressed sizes]
                nb = int(np.frombuffer(appended, "<u4", 1, off)[0])
                sizes = np.frombuffer(appended, "<u4", nb, off + 12)
                pos = off + 12 + 4 * nb
                raw = b""
                for size in sizes:
                    raw += zlib.decompress(appended[pos:pos + int(size)])
                    pos += int(size)
            else:
                n = int(np.frombuffer(appended, "<u4", 1, off)[0])
                raw = appended[off + 4:off + 4 + n]
            values = np.frombuffer(raw, dtype)
        return values.reshape(-1, ncomp) if ncomp > 1 else values

    piece = root.find("PolyData/Piece")
    out = {"counts": {k: int(v) for k, v in piece.attrib.items()}}
    for key, tag in (("point_data", "PointData"), ("cell_data", "CellData")):
        out[key] = {el.get("Name"): array(el) for el in piece.findall(f"{tag}/DataArray")}
    out["field_data"] = {el.get("Name"): array(el)
                         for el in root.findall("PolyData/FieldData/DataArray")}
    out["points"] = array(piece.find("Points/DataArray"))
    lines = {el.get("Name"): array(el) for el in piece.findall("Lines/DataArray")}
    conn = lines.get("connectivity", np.empty(0, np.int64))
    offs = lines.get("offsets", np.empty(0, np.int64))
    assert np.all(np.diff(np.concatenate([[0], offs])) == 2)  # every line has two points
    out["lines"] = conn.reshape(-1, 2)
    return out


def _touching(creader: DumpReader, step: int) -> np.ndarray:
    """Raw touching rows (delta > 0) of the contact dump at ``step`` (independent of postproc)."""
    k = int(np.searchsorted(creader.steps, step))
    assert creader.steps[k] == step
    data = creader.read(k).data
    return data[data[:, CCOL["delta"]] > 0]


def _keys(rows: np.ndarray) -> np.ndarray:
    return np.unique(pair_keys(rows[:, CCOL["id1"]].astype(np.int64),
                               rows[:, CCOL["id2"]].astype(np.int64)))


def test_every_frame_is_written_and_matches_the_dump(run):
    p, c, vtk_dir = run["p"], run["c"], run["vtk"]
    files = run["files"]
    assert files.step.tolist() == p.steps.tolist()  # stride 1: every dump frame
    assert len(p) > 20  # a real time series
    n_checked_contacts = 0
    for k, row in enumerate(files.itertuples()):
        raw = p.read(k).data
        raw = raw[np.argsort(raw[:, PCOL["id"]])]
        touching = _touching(c, row.step)
        for reader in ("xml", "pyvista"):
            if reader == "xml":
                mp, mc = read_vtp(vtk_dir / row.particles), read_vtp(vtk_dir / row.contacts)
                ppts, pdata = mp["points"], mp["point_data"]
                assert mp["counts"]["NumberOfVerts"] == len(ppts)  # one vertex per particle
                assert mc["counts"]["NumberOfVerts"] == mc["counts"]["NumberOfPolys"] == \
                    mc["counts"]["NumberOfStrips"] == 0  # contacts: lines only
                lines, cdata = mc["lines"], mc["cell_data"]
                assert mc["counts"]["NumberOfLines"] == len(lines)
            else:
                mp = pv.read(vtk_dir / row.particles)
                mc = pv.read(vtk_dir / row.contacts)
                ppts, pdata = mp.points, mp.point_data
                assert mc.n_cells == mc.n_lines
                lines = mc.lines.reshape(-1, 3)[:, 1:] if mc.n_cells else np.empty((0, 2), int)
                cdata = mc.cell_data
            # one point per particle, in id order, at its centre
            assert len(ppts) == raw.shape[0]
            np.testing.assert_array_equal(pdata["id"], raw[:, PCOL["id"]])
            np.testing.assert_array_equal(ppts[:, 0], raw[:, PCOL["x"]])
            np.testing.assert_array_equal(ppts[:, 1], raw[:, PCOL["y"]])
            np.testing.assert_array_equal(pdata["radius"], raw[:, PCOL["radius"]])
            np.testing.assert_array_equal(np.asarray(pdata["velocity"])[:, 1], raw[:, PCOL["vy"]])
            np.testing.assert_array_equal(np.asarray(pdata["omega"])[:, 2],
                                          raw[:, PCOL["omegaz"]])
            # one line cell per touching contact, joining the two ids' centres
            assert len(lines) == touching.shape[0] == row.n_contacts
            ids = np.asarray(pdata["id"])
            got = np.unique(pair_keys(ids[lines[:, 0]], ids[lines[:, 1]])) if len(lines) \
                else np.empty(0, np.int64)
            np.testing.assert_array_equal(got, _keys(touching))
            assert len(cdata["fn"]) == len(lines)
        n_checked_contacts += len(lines)
    assert n_checked_contacts > 1000


def test_crown_kinetic_energy_and_classes_equal_the_tables(run):
    crowns = pd.read_parquet(run["tables"] / "crowns.parquet")
    sample = pd.read_parquet(run["tables"] / "sample.parquet").set_index("step")
    proj = 0
    for row in run["files"].itertuples():
        m = pv.read(run["vtk"] / row.particles)
        mc = pv.read(run["vtk"] / row.contacts)
        crown = np.asarray(m.point_data["crown"])
        ek = np.asarray(m.point_data["ek"])
        proj += int((crown[m.point_data["type"] == 2] == -1).all())
        table = crowns[crowns.step == row.step].set_index("crown")
        got = np.bincount(crown[crown >= 0], weights=ek[crown >= 0], minlength=len(table))
        # same float64 inputs, only the summation order differs: rtol 1e-12 (plus an absolute
        # floor for crowns at rest, whose ek is a sum of ~1e-20 J round-off-sized terms)
        np.testing.assert_allclose(got, table.ek.to_numpy(), rtol=1e-12,
                                   atol=1e-12 * table.ek.max())
        s = sample.loc[row.step]
        assert np.isclose(ek[m.point_data["type"] == 1].sum(), s.ek_material, rtol=1e-12)
        loaded = np.asarray(m.point_data["loaded"])
        assert (loaded == 1).sum() == s.n_strong_particles
        assert (loaded == 2).sum() == s.n_rattlers
        assert (loaded != -1).sum() == s.n_particles
        cls = np.asarray(mc.cell_data["class"]) if mc.n_cells else np.empty(0)
        flag = np.asarray(mc.cell_data["projectile"]) if mc.n_cells else np.empty(0)
        assert (cls == 1).sum() == s.n_strong and (cls == 0).sum() == s.n_weak
        assert (flag == 1).sum() == s.n_projectile_contacts == (cls == -1).sum()
        assert np.isclose(m.field_data["time"][0], row.step * run["dt"], rtol=1e-15)
        if mc.n_cells:
            fn = np.asarray(mc.cell_data["fn"])
            assert np.isclose(fn[flag == 0].mean(), s.mean_fn, rtol=1e-12)
    assert proj == len(run["files"])  # the projectile is in no crown in every frame
    assert sample.n_projectile_contacts.max() > 0  # the impact is in the series


def test_new_contacts_are_the_creations_of_the_events_table(run):
    sample = pd.read_parquet(run["tables"] / "sample.parquet")
    steps = sample.step.to_numpy()
    creations = np.diff(sample.creations_cum.to_numpy(), prepend=0.0)
    new_gg = []
    for k, row in enumerate(run["files"].itertuples()):
        mc = pv.read(run["vtk"] / row.contacts)
        new = np.asarray(mc.cell_data["new"]) if mc.n_cells else np.empty(0)
        flag = np.asarray(mc.cell_data["projectile"]) if mc.n_cells else np.empty(0)
        new_gg.append(int(((new == 1) & (flag == 0)).sum()))
        if k == 0:
            assert not new.any()  # no previous frame
        else:  # independent check on the raw dumps: absent in the previous dump frame
            expect = ~np.isin(pair_keys(*(np.asarray(mc.cell_data[n], np.int64)
                                          for n in ("id1", "id2"))),
                              _keys(_touching(run["c"], int(run["p"].steps[k - 1]))))
            np.testing.assert_array_equal(new.astype(bool), expect)
    new_gg = np.asarray(new_gg)
    counted = creations > 0
    assert counted.sum() > 3
    # the events table counts creations from the first impact frame on
    first = int(np.flatnonzero(sample.creations_cum.to_numpy() > 0)[0])
    np.testing.assert_array_equal(new_gg[first:], creations[first:])
    assert steps.tolist() == run["files"].step.tolist()


def test_pvd_collections_list_every_file_with_physical_time(run):
    dt, files = run["dt"], run["files"]
    for kind in ("particles", "contacts"):
        entries = read_pvd(run["vtk"] / f"{kind}.pvd")
        assert [f for _, f in entries] == files[kind].tolist()
        times = np.array([t for t, _ in entries])
        np.testing.assert_allclose(times, files.step.to_numpy() * dt, rtol=1e-15)
        assert np.all(np.diff(times) > 0) and times[0] == 0.0
        assert all((run["vtk"] / f).is_file() for _, f in entries)
    assert not [f for f in run["vtk"].iterdir() if f.name.startswith(".")]  # no temp files
    assert "compressor=\"vtkZLibDataCompressor\"" in (run["vtk"] / files.particles[1]).read_text(
        errors="replace")[:400]


def test_radius_drives_a_unit_sphere_glyph(run):
    import vtk

    name = run["files"].particles.iloc[-1]
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(run["vtk"] / name))
    reader.Update()
    poly = reader.GetOutput()
    assert poly.GetPointData().GetScalars().GetName() == "radius"  # active scalars
    sphere = vtk.vtkSphereSource()
    sphere.SetRadius(1.0)
    sphere.SetThetaResolution(12)
    sphere.SetPhiResolution(8)
    sphere.Update()
    glyph = vtk.vtkGlyph3D()  # ParaView's Glyph: scale by the active scalars, factor 1
    glyph.SetInputData(poly)
    glyph.SetSourceConnection(sphere.GetOutputPort())
    glyph.SetScaleModeToScaleByScalar()
    glyph.SetScaleFactor(1.0)
    glyph.OrientOff()
    glyph.Update()
    out = pv.wrap(glyph.GetOutput())
    n, k = poly.GetNumberOfPoints(), sphere.GetOutput().GetNumberOfPoints()
    pts = np.asarray(out.points, dtype=float).reshape(n, k, 3)
    centres = pv.wrap(poly).points
    dist = np.linalg.norm(pts - centres[:, None, :], axis=2)
    radius = pv.wrap(poly).point_data["radius"]
    np.testing.assert_allclose(dist, np.repeat(radius[:, None], k, axis=1), rtol=1e-5)
    # and pyvista's glyph with an explicit Scale Array = radius
    g2 = pv.wrap(poly).glyph(geom=pv.Sphere(radius=1.0), scale="radius", factor=1.0,
                             orient=False)
    ball = pv.Sphere(radius=1.0)
    pts2 = np.asarray(g2.points, dtype=float).reshape(n, ball.n_points, 3)
    dist2 = np.linalg.norm(pts2 - centres[:, None, :], axis=2)
    np.testing.assert_allclose(dist2, np.repeat(radius[:, None], ball.n_points, axis=1),
                               rtol=1e-5)
    assert radius.min() < 0.9 * radius.max()  # polydisperse: the scaling is not trivial


def test_stride_writes_every_kth_frame_and_compares_with_the_previous_dump_frame(run, tmp_path):
    out = run["base"] / "vtk_stride"
    shutil.copytree(run["vtk"], out)  # a stride-1 folder: its extra frames must go
    files = write_vtk(run["run_dir"], out, stride=3)
    steps = run["p"].steps
    assert files.step.tolist() == steps[::3].tolist()
    frames = sorted(f.name for f in out.glob("particles_*.vtp"))
    assert frames == sorted(files.particles.tolist()) and len(frames) == len(steps[::3])
    assert len(list(out.glob("contacts_*.vtp"))) == len(steps[::3])
    full = run["vtk"]
    for row in files.itertuples():  # same content as the stride-1 frame, 'new' included
        a, b = pv.read(out / row.contacts), pv.read(full / row.contacts)
        assert a.n_cells == b.n_cells
        for name in ("new", "fn", "class"):
            if a.n_cells:
                np.testing.assert_array_equal(a.cell_data[name], b.cell_data[name])
    entries = read_pvd(out / "particles.pvd")
    np.testing.assert_allclose([t for t, _ in entries], steps[::3] * run["dt"], rtol=1e-15)


def test_ascii_option_and_static_geometry(run, tmp_path):
    out = tmp_path / "ascii"
    assert main(["vtk", str(run["run_dir"]), "--out", str(out), "--stride", "1000", "--ascii",
                 "-q"]) == 0
    name = sorted(out.glob("particles_*.vtp"))[0]
    text = name.read_text()
    assert 'format="ascii"' in text and "appended" not in text
    a, b = pv.read(name), pv.read(run["vtk"] / name.name)
    np.testing.assert_array_equal(a.point_data["ek"], b.point_data["ek"])
    params = run["params"]
    walls = read_vtp(out / "walls.vtp")
    expect = int(params["WALL_BOTTOM"]) + 2 * int(params["WALL_SIDES"])
    assert len(walls["lines"]) == expect == len(walls["cell_data"]["wall"])
    assert read_vtp(name)["field_data"]["step"][0] == int(name.stem.split("_")[1])
    crowns = pv.read(out / "crowns.vtp")
    summary = json.loads((run["tables"] / "summary.json").read_text())
    n = int(summary["run"]["n_crowns"])
    assert sorted(np.asarray(crowns.cell_data["crown"]).tolist()) == list(range(n))
    centre = np.array([summary["run"]["impact_x"], summary["run"]["impact_y"]])
    d = np.linalg.norm(crowns.points[:, :2] - centre, axis=1)
    w = float(summary["run"]["crown_width"])
    assert d.max() <= n * w * (1 + 1e-9)
    assert crowns.points[:, 1].max() <= centre[1] + 1e-9  # half-annuli below the impact point
    if int(params["WALL_SIDES"]):
        assert crowns.points[:, 0].min() >= float(params["wall_xlo"]) - 1e-9
        assert crowns.points[:, 0].max() <= float(params["wall_xhi"]) + 1e-9
    assert main(["vtk", str(run["run_dir"]), "--out", str(tmp_path / "x"), "--stride", "0",
                 "-q"]) == 2


def test_render_makes_non_blank_snapshots_and_a_gif(run, tmp_path):
    from PIL import Image

    from postproc.render import render_run

    out = tmp_path / "render"
    t_end = float(run["p"].steps[-1] * run["dt"])
    written = render_run(run["run_dir"], out, times=[0.0, 0.5 * t_end], color="ek",
                         movie="gif", movie_frames=3, window_size=(480, 300))
    pngs = sorted(out.glob("snapshot_*.png"))
    assert len(pngs) == 2 and out / "movie.gif" in written
    for path in pngs:
        img = np.asarray(Image.open(path).convert("RGB"))
        assert img.shape == (300, 480, 3)
        colours = np.unique(img.reshape(-1, 3), axis=0)
        assert len(colours) > 100
        assert (img.min(axis=2) < 240).mean() > 0.15  # not white background only
    assert Image.open(out / "movie.gif").n_frames == 3
    # default times (from the tables): first frame, KE peak of crown 1, last frame
    written = render_run(run["run_dir"], tmp_path / "default", tables_dir=run["tables"],
                         window_size=(240, 160))
    assert 2 <= len(written) <= 3
    assert written[0].name.endswith(f"{int(run['p'].steps[0]):06d}.png")
    assert written[-1].name.endswith(f"{int(run['p'].steps[-1]):06d}.png")


def test_default_ke_peak_time_from_frames_equals_the_tables(run):
    from postproc.render import ke_peak_time_from_frames, ke_peak_time_from_tables
    from postproc.run import Run

    opened = Run.open(run["run_dir"])
    t = ke_peak_time_from_frames(opened)
    assert t == ke_peak_time_from_tables(run["tables"])
    summary = json.loads((run["tables"] / "summary.json").read_text())
    assert t == summary["crowns"][1]["ke_peak_time"]
    assert 0.0 < t < float(opened.steps[-1] * run["dt"])  # during the impact, not the release


def test_projectile_contact_arrays_count_what_n_contacts_leaves_out(run):
    """n_contacts / max_fn / loaded are grain-grain only; n_projectile_contacts and
    max_fn_projectile beside them count the contacts with the projectile."""
    sample = pd.read_parquet(run["tables"] / "sample.parquet").set_index("step")
    seen = 0
    for row in run["files"].itertuples():
        m = pv.read(run["vtk"] / row.particles)
        mc = pv.read(run["vtk"] / row.contacts)
        n_proj = np.asarray(m.point_data["n_projectile_contacts"])
        fn_proj = np.asarray(m.point_data["max_fn_projectile"])
        is_proj = np.asarray(m.point_data["type"]) == 2
        s = sample.loc[row.step]
        # each projectile contact is counted once on the projectile and once on its grain
        assert n_proj[is_proj].sum() == s.n_projectile_contacts == n_proj[~is_proj].sum()
        assert ((fn_proj > 0) <= (n_proj > 0)).all()
        if mc.n_cells and s.n_projectile_contacts:
            fn = np.asarray(mc.cell_data["fn"])[np.asarray(mc.cell_data["projectile"]) == 1]
            assert np.isclose(fn_proj[is_proj].max(), fn.max(), rtol=1e-12)
            seen += 1
    assert seen > 0


def test_render_cli_log_has_no_vtk_warning_and_states_the_range(run, tmp_path):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "postproc", "render", str(run["run_dir"]), "--out",
                           str(tmp_path / "r"), "--times", "0.01", "--width", "400", "--height", "300"],
                          capture_output=True, text=True, timeout=300, env={**os.environ, "DISPLAY": ""})
    assert proc.returncode == 0, proc.stderr[-2000:]
    log = proc.stdout + proc.stderr
    assert "WARN" not in log and "X server" not in log, log
    assert "colour range: speed 0 .. 5 m/s" in log
    assert len(list((tmp_path / "r").glob("snapshot_*.png"))) == 1
