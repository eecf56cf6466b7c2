"""The pvpython script workflows/scripts/paraview_view.py renders a run's VTK folder headless
(Debian's ParaView under xvfb-run); skipped where pvpython or xvfb-run is not installed (the
default set-up installs neither: `apt-get install -y paraview python3-paraview xvfb`)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

SCRIPT = REPO / "workflows" / "scripts" / "paraview_view.py"


def test_paraview_script_renders_the_run_headless(impacts_12x8: dict[str, Path], tmp_path: Path) -> None:
    if shutil.which("pvpython") is None or shutil.which("xvfb-run") is None:
        pytest.skip("pvpython or xvfb-run not installed (apt-get install -y paraview python3-paraview xvfb)")
    vtk = tmp_path / "vtk"
    proc = subprocess.run([sys.executable, "-m", "postproc", "vtk", str(impacts_12x8["friction"]),
                           "--out", str(vtk), "-q"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    png = tmp_path / "view.png"
    # a display number of this process's own: `xvfb-run -a` races with another xvfb-run started
    # at the same moment (two test sessions on one machine) for the first free number
    display = str(200 + os.getpid() % 700)
    proc = subprocess.run(["xvfb-run", "-n", display, "-s", "-screen 0 1600x1000x24", "pvpython", str(SCRIPT),
                           str(vtk), "--out", str(png), "--time", "0.01", "--width", "800",
                           "--height", "500"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "wrote" in proc.stdout
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    assert img.shape[:2] == (500, 800)
    # the projectile is an opaque red sphere: strongly red pixels exist
    red = (img[..., 0] > 0.7) & (img[..., 1] < 0.2) & (img[..., 2] < 0.2)
    assert red.sum() > 50, red.sum()
    # something is drawn on the white background (grains, chains, walls)
    assert (np.abs(img - 1.0).sum(axis=2) > 0.3).mean() > 0.05
