"""Copy the paper scene's figures into docs/ and write docs/paper_summary.md from its tables.

    .venv/bin/python scripts/paper_docs.py [--run results/paper]

Reads only results/<run>/figures/*.png, results/<run>/tables/summary.json and run.json: the
README numbers come from the tables, never typed by hand (`make docs` runs everything).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FIGURES = ("fig2a", "fig2b", "fig3", "fig4a", "fig4b", "fig5a", "fig5b", "fig6a", "fig6b", "fig7a",
           "fig7b", "energy_budget")


def _fmt(value, spec: str = ".4g") -> str:
    return "n/a" if value is None else format(value, spec)


def _projectile_line(p: dict) -> str:
    """The projectile's outcome at its first exit from contact (postproc.summary.projectile_outcome):
    restitution only for a rebound; a deflection or a burial is named as such."""
    o = p.get("outcome") or {}
    head = f"- Projectile: penetration {_fmt(p['penetration'] * 1e3, '.1f')} mm; "
    kind = o.get("class")
    if kind == "rebound":
        return (head + f"rebound (exit at {_fmt(o.get('exit_time', 0.0) * 1e3, '.1f')} ms, "
                f"{_fmt(o.get('exit_angle_deg'), '.0f')} deg from the vertical), normal restitution "
                f"{_fmt(o.get('restitution_normal'), '.3f')}, energy restitution "
                f"{_fmt(o.get('restitution_energy'), '.3f')}.")
    if kind == "deflection":
        return (head + f"deflected, not a rebound: it leaves its first contact "
                f"{_fmt(o.get('exit_angle_deg'), '.0f')} deg from the vertical ({_fmt(o.get('deflection_deg'), '.0f')} "
                f"deg from its incoming direction); the first grain touched sits "
                f"{_fmt(o.get('first_grain_offset_deg'), '.0f')} deg off the vertical; no restitution reported.")
    return head + (f"{kind}: it does not leave the bed in the run." if kind else "no outcome recorded.")


def _front_line(summary: dict, old: dict) -> str:
    """The front speed from the fits over crowns >= 1 (onsets and peaks, with their standard
    errors); the old fit, crown 0 included (its maximum is the projectile's later collisions),
    only when those are absent."""
    on, pk = summary.get("front_onset") or {}, summary.get("front_peak") or {}
    if on.get("speed") is None:
        return f"- Front speed (fit of KE-peak time against crown distance): **{_fmt(old.get('speed'), '.0f')} m/s**."
    return (f"- Front speed, fitted over crowns {on['crowns_used'][0]}-{on['crowns_used'][-1]} (>= "
            f"{on['min_grains']} grains): **{on['speed']:.0f} +- {on['speed_stderr']:.0f} m/s** from the "
            f"KE onsets (10 % of the peak), {pk['speed']:.0f} +- {pk['speed_stderr']:.0f} m/s from the KE "
            "peaks (standard errors of the fits).")


def summary_markdown(summary: dict, run: dict, impact_log: str) -> str:
    """Markdown of the headline numbers of one run."""
    p, e, f = summary["projectile"], summary["energy"], summary["front"]
    rm = float(run["params"]["RM"])
    lines = [
        f"Scene `{run.get('scene_name', '?')}`: {run['params']['n_grains']} grains, dt = {run['dt']:.3e} s, "
        f"{run['params']['last_step']} steps ({run['params']['last_step'] * run['dt']:.2f} s), "
        f"{run['liggghts_version']}, git {run['git_revision'][:10]}. {impact_log}",
        "",
        "| crown h (Rm) | KE peak time (ms) | KE peak (J) | openings (final) | openings stop (s) |",
        "|---|---|---|---|---|",
    ]
    for c in summary["crowns"]:
        lines.append(f"| {c['h'] / rm:.0f} | {_fmt(c.get('ke_peak_time', 0) * 1e3, '.2f')} | "
                     f"{_fmt(c.get('ke_peak'), '.4g')} | {c.get('openings_final', 'n/a')} | "
                     f"{_fmt(c.get('openings_stop_time'), '.2f')} |")
    t_run = run["params"]["last_step"] * run["dt"]
    late = [c for c in summary["crowns"] if (c.get("openings_stop_time") or 0) > 0.9 * t_run]
    lines += [
        "",
        "Openings stop = the earliest time after which a crown's cumulative openings grow by less "
        "than 1 % of their final value" + (f"; in {len(late)} of {len(summary['crowns'])} crowns it is "
                                          f"within the last 10 % of the {t_run:.1f} s run, i.e. openings "
                                          "have not stopped yet" if late else "") + ".",
        _front_line(summary, f),
        _projectile_line(p),
        f"- Energy: input {e['e_input']:.0f} J (projectile {e['e_projectile_release']:.0f} J, "
        "the rest strain "
        f"energy stored in the deposit); friction work at the end {e['w_friction_final']:.0f} J; "
        f"energy injected by the stiffness change of LIGGGHTS's tangential spring (largest) "
        f"{100 * e.get('spring_source_max', float('nan')):.2f} % of the input; largest excess of the total "
        f"over input + that source {100 * e['max_excess']:.2f} % (without it "
        f"{100 * e.get('max_excess_uncorrected', float('nan')):.2f} %); kinetic energy against LIGGGHTS's "
        f"own total: {e['ke_check']:.1e} (relative).",
        (f"- Every step analysed (live mode): events, the spring source and the KE peaks follow all "
         f"{run['params']['last_step']} steps; the largest decrease of the friction work between two "
         f"steps is {_fmt(e.get('w_friction_max_drop'), '.1e')} of the input."
         if run.get("mode") == "live" else
         f"- The spring-source term is integrated between dump frames: with `dump_every` = "
         f"{run['params']['DUMP_EVERY']} it is an estimate (it closes the budget at 1-2 steps; see "
         "`postproc/README.md`)."),
    ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", default="results/paper")
    args = parser.parse_args()
    run_dir = REPO / args.run
    docs = REPO / "docs"
    docs.mkdir(exist_ok=True)
    for name in FIGURES:
        src = run_dir / "figures" / f"{name}.png"
        if src.is_file():
            shutil.copyfile(src, docs / f"paper_{name}.png")
    # snapshots of `postproc render` (before impact, KE peak of crown 1, end): keep the peak
    snaps = sorted((run_dir / "render-docs").glob("snapshot_*.png"))
    if len(snaps) == 3:
        shutil.copyfile(snaps[1], docs / "paper_snapshot.png")
    summary = json.loads((run_dir / "tables" / "summary.json").read_text())
    run = json.loads((run_dir / "impact" / "run.json").read_text())
    wall = run.get("live_wall_time_s") or run.get("wall_time_s")
    mode = "live, every step analysed" if run.get("mode") == "live" else "LIGGGHTS loop"
    note = f"Impact wall time {wall:.0f} s ({mode})." if wall else ""
    (docs / "paper_summary.md").write_text(summary_markdown(summary, run, note))
    print((docs / "paper_summary.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
