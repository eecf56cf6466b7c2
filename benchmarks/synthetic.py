"""Synthetic dumps: the paper frames tiled side by side and cycled, to any size (P2, P3).

The same text layout and number formats as the decks (decks/outputs/particles.lig, the
contact dump of decks/outputs/contacts.lig).
"""

from __future__ import annotations

import io
import json
import time
from pathlib import Path
from typing import Any

PARTICLE_FMT = "%d %d %.9g %.9g %.10g %.10g %.9g %.9g %.9g %.9g %.9g"  # decks/outputs/particles.lig
CONTACT_FMT = "%d %d %g %g %g %g %g %g %g"  # dump local default (decks/outputs/contacts.lig)


def _format_rows(data, fmt: str) -> bytes:
    import numpy as np

    buf = io.BytesIO()
    np.savetxt(buf, data, fmt=fmt.split(" "), delimiter=" ", newline=" \n")
    return buf.getvalue()


def _frame_header(step: int, n: int, kind: str, box: tuple[float, float, float, float]) -> bytes:
    word, cols = ("ATOMS", "id type radius mass x y vx vy omegaz v_fwall_x v_fwall_y") \
        if kind == "atoms" else ("ENTRIES",
                                 " ".join(f"c_contacts[{i}]" for i in (1, 2, 4, 5, 6, 7, 8, 9, 10)))
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF {word}\n{n}\nITEM: BOX BOUNDS ff mm ff\n"
            f"{box[0]:g} {box[1]:g}\n{box[2]:g} {box[3]:g}\n-0.614687 0.614687\n"
            f"ITEM: {word} {cols} \n").encode()


def write_synthetic(src: Path, dst: Path, tiles: int, target_bytes: float, n_source: int = 16
                    ) -> dict[str, Any]:
    """Write a synthetic run folder (run.json, particles.dump, contacts.dump) of about
    ``target_bytes`` of dumps: ``tiles`` copies of paper frames side by side, cycled."""
    import numpy as np

    from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
    from postproc.io.dump import DumpReader

    t0 = time.perf_counter()
    dst.mkdir(parents=True, exist_ok=True)
    info = json.loads((src / "run.json").read_text())
    params = info["params"]
    width = float(params.get("wall_xhi", 30.0)) - float(params.get("wall_xlo", 0.0))
    params["WALL_SIDES"] = 0  # tiles lie beyond the side walls
    info["synthetic"] = {"source": str(src), "tiles": tiles}
    info.pop("frames", None)  # written below, once the number of frames is known
    pr = DumpReader(src / "particles.dump", PARTICLE_COLUMNS)
    cr = DumpReader(src / "contacts.dump", CONTACT_COLUMNS)
    csteps = {int(s): k for k, s in enumerate(cr.steps)}
    # n_source consecutive frames from a third of the run, played forth and back
    # (0, 1, .., n-1, n-2, .., 1, 0, 1, ..): every transition is one between two consecutive
    # real frames, so the energy budget and its spring-source integral stay consistent and the
    # stability check of the pipeline accepts the run.
    n_source = max(2, min(n_source, len(pr)))
    start = min(len(pr) // 3, len(pr) - n_source)
    picks = np.arange(start, start + n_source)
    order = list(range(n_source)) + list(range(n_source - 2, 0, -1))
    bodies = []
    half = tiles // 2
    for k in picks:
        p = pr.read(int(k)).data
        c = cr.read(csteps[int(pr.steps[k])]).data
        nid = int(p[:, 0].max())
        ps, cs = [], []
        for t in range(tiles):
            q = p.copy()
            q[:, 0] += t * nid
            q[:, 4] += (t - half) * width
            if t != half:
                q[q[:, 1] == 2, 1] = 1
            ps.append(q)
            d = c.copy()
            d[:, 0:2] += t * nid
            cs.append(d)
        P, C = np.vstack(ps), np.vstack(cs)
        bodies.append((P.shape[0], _format_rows(P, PARTICLE_FMT), C.shape[0], _format_rows(C, CONTACT_FMT)))
    box = (-half * width, (tiles - half) * width, 0.0, 39.5859)
    every = int(params.get("DUMP_EVERY", 100))
    written = 0
    frames = 0
    with open(dst / "particles.dump", "wb") as fp, open(dst / "contacts.dump", "wb") as fc:
        while written < target_bytes or frames < 2:
            npart, pbody, ncont, cbody = bodies[order[frames % len(order)]]
            step = frames * every
            a = _frame_header(step, npart, "atoms", box) + pbody
            b = _frame_header(step, ncont, "entries", box) + cbody
            fp.write(a)
            fc.write(b)
            written += len(a) + len(b)
            frames += 1
    # run.json last (its presence marks a complete run) with the frames each dump holds
    info["frames"] = {"particles.dump": frames, "contacts.dump": frames}
    info["params"]["last_step"] = (frames - 1) * every
    (dst / "run.json").write_text(json.dumps(info, indent=1))
    return {"frames": frames, "bytes": written, "tiles": tiles,
            "particles_per_frame": bodies[0][0], "seconds": time.perf_counter() - t0}

