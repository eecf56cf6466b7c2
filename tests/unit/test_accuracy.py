"""workflows/scripts/accuracy_*.py: metric errors on hand-made tables, config errors, the planned study, the
report from hand-made runs. (The Snakemake study: integration/test_accuracy_workflow.py.)"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import REPO
from postproc.scene import SceneError, read_yaml

sys.path.insert(0, str(REPO / "workflows" / "scripts"))  # the study's scripts
import accuracy_report as acc  # noqa: E402

TINY = REPO / "workflows" / "config" / "accuracy-tiny.yaml"


def _summary(peak_t, peak, stop, speed, restitution, excess):
    return {"crowns": [{"crown": k, "ke_peak_time": t, "ke_peak": p, "openings_stop_time": s}
                       for k, (t, p, s) in enumerate(zip(peak_t, peak, stop))],
            "front": {"speed": speed}, "projectile": {"outcome": {"restitution_normal": restitution}},
            "energy": {"max_excess": excess}}


def _crowns(grains, openings, w2s, s2w):
    rows = []
    for k in range(len(grains)):
        rows.append({"crown": k, "step": 0, "n_particles": grains[k], "openings_cum": 0,
                     "weak_to_strong_cum": 0, "strong_to_weak_cum": 0})
        rows.append({"crown": k, "step": 100, "n_particles": grains[k], "openings_cum": openings[k],
                     "weak_to_strong_cum": w2s[k], "strong_to_weak_cum": s2w[k]})
    return pd.DataFrame(rows)


REF = _summary([0.01, 0.02, 0.03], [100.0, 50.0, 10.0], [0.4, 0.3, 0.2], 1000.0, 0.04, -0.001)
VAR = _summary([0.011, 0.02, 0.06], [90.0, 55.0, 1.0], [0.3, 0.33, 0.9], 900.0, 0.05, 0.003)
# crown 2 holds 5 grains (< 20): left out of the KE-peak errors, not of the counts
REF_CROWNS = _crowns([30, 30, 5], [200, 150, 50], [100, 400, 10], [50, 99, 1000])
VAR_CROWNS = _crowns([30, 30, 5], [220, 120, 80], [100, 300, 0], [60, 99, 0])


def test_metric_errors_on_hand_made_tables() -> None:
    err = acc.metric_errors(VAR, REF, VAR_CROWNS, REF_CROWNS, min_crown_grains=20, min_count=100)
    expected = {"ke_peak_time": 0.1, "ke_peak": 0.1, "front_speed": 0.1,
                "openings": 0.2,           # crowns 0, 1 (ref 200, 150): 0.1, 0.2
                "weak_to_strong": 0.25,    # crowns 0, 1 (ref 100, 400): 0, 0.25
                "strong_to_weak": 1.0,     # crown 2 only (ref 1000 -> 0)
                "openings_stop_time": 0.25,  # crowns 0, 1: 0.1 / 0.4, 0.03 / 0.3
                "restitution": 0.25, "energy_excess": 0.003}
    assert err == pytest.approx(expected, rel=1e-12)
    assert acc.worst(err) == ("strong_to_weak", pytest.approx(1.0))
    assert not acc.within(err, 0.02)


def test_reference_against_itself_has_zero_errors() -> None:
    err = acc.metric_errors(REF, REF, REF_CROWNS, REF_CROWNS, 20, 100)
    assert all(err[m] == 0.0 for m in acc.METRICS if m != "energy_excess")
    assert err["energy_excess"] == -0.001 and acc.within(err, 0.02)


def test_missing_values() -> None:
    assert math.isnan(acc.rel_error(3.0, None))     # the reference lacks it: undefined
    assert acc.rel_error(None, 2.0) == math.inf      # only the variant lacks it: a failure
    assert acc.rel_error(0.0, 0.0) == 0.0 and acc.rel_error(1.0, 0.0) == math.inf
    var = {**VAR, "front": {"speed": None}}
    ref = {**REF, "front": {"speed": None}}
    err = acc.metric_errors(var, ref, VAR_CROWNS, REF_CROWNS, 20, 100)
    assert math.isnan(err["front_speed"])
    # no crown with enough grains: the KE-peak errors are undefined, and skipped by within()
    err = acc.metric_errors(REF, REF, REF_CROWNS, REF_CROWNS, 1000, 100)
    assert math.isnan(err["ke_peak"]) and acc.within(err, 0.02)
    # a smaller sample lacks the outer crown: only crowns present in both count
    small = VAR_CROWNS[VAR_CROWNS["crown"] < 2]
    err = acc.metric_errors(VAR, REF, small, REF_CROWNS, 20, 100)
    assert math.isnan(err["strong_to_weak"]) and err["openings"] == pytest.approx(0.2)


def _row(family, variant, ref, total, worst_error, ok):
    return {"family": family, "variant": variant, "is_reference": ref, "total_s": total, "total_cpu_s": total,
            "worst_error": worst_error, "worst_metric": "ke_peak", "within_tolerance": ok,
            "worst_error_no_events": worst_error, "worst_metric_no_events": "ke_peak",
            "within_tolerance_no_events": ok,
            "dt_fraction": 0.1, "dump_every": 100, "g_scale": 1, "length_rm": 100, "depth_rm": 50}


def test_cheapest_sentence() -> None:
    table = pd.DataFrame([_row("dump_every", "10", True, 40.0, 0.0, True),
                          _row("dump_every", "100", False, 10.0, 0.01, True),
                          _row("dump_every", "2000", False, 8.0, 0.3, False)])
    table["speedup_vs_reference"] = 40.0 / table["total_s"]
    text = acc.cheapest_sentence(table, 0.02)
    assert "1 stays within 2 %" in text and "dump_every = 100" in text
    assert "10.0 s" in text and "40.0 s" in text and "4.0x faster" in text
    table.loc[1, "within_tolerance"] = False
    text = acc.cheapest_sentence(table, 0.02)
    assert text.startswith("None of the 2") and "closest is dump_every = 100" in text
    assert "every metric but the event counts" in acc.cheapest_sentence(table, 0.02, events=False)


def test_tiny_study_plan() -> None:
    study = acc.load_study(read_yaml(TINY), "tiny")
    # the default setting is shared by three families: 4 settings in the files mode on 2 seeds each;
    # the dump family runs live, in runs of its own, on seed 1 only: 10 runs, 4 deposits (G x1,
    # G x0.1, each on seeds 1 and 2)
    assert study.realisations == 2
    assert len(study.variants) == 8 and len(study.run_keys) == 10
    assert study.live_keys == ["dt0.1_dump100_g1_40x20_live/r=001", "dt0.1_dump50_g1_40x20_live/r=001"]
    assert study.table_every("dt0.1_dump50_g1_40x20_live/r=001") == 50
    assert study.deposit_keys == ["g0.1/r=001", "g0.1/r=002", "g1/r=001", "g1/r=002"]
    refs = {v.family: v.value for v in study.variants if v.is_reference}
    assert refs == {"dt_fraction": 0.05, "dump_every": 50, "g_scale": 1, "size_rm": [40, 20]}
    small = study.impact_vars("dt0.1_dump100_g1_30x15/r=001")
    assert (small["L_RM"], small["D_RM"], small["CHECKPOINT"]) == (30, 15, 0)
    # the smaller sample is trimmed from the same seed's full-size deposit; a softer G is its own deposit
    assert study.deposit_of("dt0.1_dump100_g1_30x15/r=002") == "g1/r=002"
    assert study.deposit_of("dt0.05_dump200_g1_40x20/r=002") == "g1/r=002"
    assert study.deposit_vars("g1/r=001")["L_RM"] == 40
    assert study.deposit_vars("g0.1/r=001")["G"] == pytest.approx(4e9)
    # seed k is the scene's seed + k - 1: another deposit, the same impact point
    seeds = {k: study.scenes[f"dt0.1_dump100_g1_40x20/r=00{k}"]["sample"]["seed"] for k in (1, 2)}
    assert seeds[2] == seeds[1] + 1
    assert study.deposit_vars("g1/r=002")["SEED"] != study.deposit_vars("g1/r=001")["SEED"]
    assert study.impact_vars("dt0.1_dump100_g1_40x20/r=002")["X_OFFSET_RM"] == \
        study.impact_vars("dt0.1_dump100_g1_40x20/r=001")["X_OFFSET_RM"]
    soft = study.impact_vars("dt0.1_dump32_g0.1_40x20/r=002")  # dumps every ~1.7 ms as the defaults
    assert soft["G"] == pytest.approx(4e9) and soft["DUMP_EVERY"] == 32
    assert study.impact_vars("dt0.05_dump200_g1_40x20/r=001")["DUMP_EVERY"] == 200
    # seed 1 is timed timing_repeats times, the others once
    assert study.timed(study.file_keys, True) == [k for k in study.file_keys if k.endswith("r=001")]
    assert len(study.timed(study.file_keys, False)) == 4 and study.timed(study.live_keys, False) == []


def _config(**changes):
    cfg = read_yaml(TINY)
    for dotted, value in changes.items():
        node = cfg["accuracy"]
        *parents, last = dotted.split(".")
        for p in parents:
            node = node[p]
        if value is None:
            del node[last]
        else:
            node[last] = value
    return cfg


@pytest.mark.parametrize("changes, message", [
    ({"colour": "red"}, "tiny: accuracy.colour = 'red': unknown key; allowed keys here:"),
    ({"families.dt_fraction": [0.1, 0.6]}, "tiny: accuracy.families.dt_fraction.1 = 0.6: must be <= 0.5"),
    ({"families.dump_every": [0, 100]}, "tiny: accuracy.families.dump_every.0 = 0: must be >= 1"),
    ({"families.g_scale": [1, 2]}, "tiny: accuracy.families.g_scale.1 = 2: must be <= 1"),
    ({"families.size_rm": [[40, 20, 1]]}, "tiny: accuracy.families.size_rm.0 = [40, 20, 1]:"),
    ({"t_end": None}, "tiny: accuracy: 't_end' is a required property"),
    ({"families.size_rm": [[60, 20]]},
     "tiny: accuracy.families.size_rm = [60, 20]: must be at most the deposit's size"),
    ({"families.size_rm": [[6, 20]]},
     "tiny: accuracy.families.size_rm (6x20, seed 1): sample.length_rm = 6.0: must be at least 4"),
])
def test_config_errors_are_one_line(changes, message) -> None:
    with pytest.raises(SceneError) as info:
        acc.load_study(_config(**changes), "tiny")
    text = str(info.value)
    assert "\n" not in text and text.startswith(message), text


def test_missing_section() -> None:
    with pytest.raises(SceneError, match="accuracy: missing; use --configfile"):
        acc.load_study({"scenes": ["demo"]}, "cfg")


def _write_run(root: Path, key: str, summary, crowns, seconds: float, cpu_lines: str | None = None) -> None:
    run = root / "study" / "runs" / key
    (run / "tables").mkdir(parents=True)
    (run / "impact").mkdir()
    (run / "tables" / "summary.json").write_text(json.dumps(summary))
    crowns.to_parquet(run / "tables" / "crowns.parquet")
    (run / "impact" / "run.json").write_text(json.dumps({"dt": 1e-5}))
    (run / "impact" / "particles.dump").write_bytes(b"x" * 1000)
    for phase, s in (("impact", seconds), ("analyse", 1.0)):
        (run / f"benchmark_{phase}.tsv").write_text(
            "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
            f"{s}\t0:00:10\t50.5\t1\t1\t1\t0\t0\t90\t{s - 0.5}\n")
    if cpu_lines is not None:  # bash's time, "wall user sys" per execution
        (run / "cpu_impact.txt").write_text(cpu_lines)


def _scaled(summary, crowns, f):
    """A hand-made run whose every number is ``f`` times the given one's (another seed)."""
    out = json.loads(json.dumps(summary))
    for c in out["crowns"]:
        c.update({k: c[k] * f for k in ("ke_peak_time", "ke_peak", "openings_stop_time")})
    out["front"]["speed"] *= f
    out["projectile"]["outcome"]["restitution_normal"] *= f
    crowns = crowns.copy()
    for col in ("openings_cum", "weak_to_strong_cum", "strong_to_weak_cum"):
        crowns[col] = crowns[col] * f
    return out, crowns


def test_report_from_hand_made_runs(tmp_path: Path) -> None:
    """csv, md, Pareto figure and the docs page: a dump family on seed 1 (the deterministic table)
    and a dt family on 3 seeds whose cheaper member is within the seed-to-seed spread of its
    reference on every metric but the KE peak (the verdict table)."""
    _write_run(tmp_path, "ref/r=001", REF, REF_CROWNS, 40.0)
    # the CPU time of bash's time (median of 3 executions: 9.5 s) wins over the benchmark's sample
    _write_run(tmp_path, "var/r=001", VAR, VAR_CROWNS, 10.0, "30.0 9.0 0.5\n31.0 9.5 0.5\n29.0 8.0 0.25\n")
    for k, f in ((1, 1.0), (2, 1.1), (3, 0.85)):        # the reference's seeds: a 10-15 % spread
        ref, ref_crowns = _scaled(REF, REF_CROWNS, f)
        var, var_crowns = _scaled(REF, REF_CROWNS, f * (1 + 0.001 * (k - 2)))  # 0.1 % off, seed by seed
        var["crowns"][1]["ke_peak"] *= 1.5                                    # but crown 1's peak is 50 % off
        _write_run(tmp_path, f"fine/r=00{k}", ref, ref_crowns, 20.0 + k)
        _write_run(tmp_path, f"coarse/r=00{k}", var, var_crowns, 4.0 + k)
    setting = dict(acc.DEFAULTS)
    variants = [("dump_every", 10, "ref", "ref", True, [1]), ("dump_every", 100, "var", "ref", False, [1]),
                ("dt_fraction", 0.025, "fine", "fine", True, [1, 2, 3]),
                ("dt_fraction", 0.1, "coarse", "fine", False, [1, 2, 3])]
    manifest = {"scene": "demo", "out": "study", "t_end": 0.05, "dt_hertz_fraction": 0.2,
                "defaults": setting, "min_crown_grains": 20, "min_count": 100, "tolerance": 0.02,
                "realisations": 3, "timing_repeats": 1,
                "variants": [{"family": fam, "value": val, "setting": setting, "key": key, "reference_key": ref,
                              "is_reference": is_ref, "seeds": seeds}
                             for fam, val, key, ref, is_ref, seeds in variants]}
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    written = acc.write_report(tmp_path / "manifest.json", tmp_path / "out", tmp_path / "docs", root=tmp_path)
    table = pd.read_csv(written["csv"], dtype={"variant": str})
    dump = table[table["family"] == "dump_every"]
    assert dump["err_openings"].tolist() == [0.0, pytest.approx(0.2)]
    assert dump["liggghts_s"].tolist() == [40.0, 10.0] and dump["dump_bytes"].tolist() == [1000, 1000]
    assert dump["total_s"].tolist() == [41.0, 11.0]
    # the speed-up is a ratio of CPU times: (39.5 + 0.5) / (9.5 + 0.5)
    assert dump["liggghts_cpu_s"].tolist() == [39.5, 9.5]
    assert dump["speedup_vs_reference"].tolist() == [1.0, pytest.approx(40 / 10.0)]
    # the costs of a family on 3 seeds are seed 1's; the medians over the seeds are beside them
    dt = table[table["family"] == "dt_fraction"].set_index("variant")
    assert dt.loc["0.1", "liggghts_s"] == 5.0 and dt.loc["0.025", "liggghts_s"] == 21.0
    assert dt.loc["0.1", "liggghts_s_seeds"] == 6.0 and dt.loc["0.025", "liggghts_s_seeds"] == 22.0
    assert dt.loc["0.1", "speedup_vs_reference"] == pytest.approx(21 / 5)
    # the paired tests: only the dt family's cheaper member is judged
    ens = pd.read_csv(written["ensemble_csv"], dtype={"variant": str})
    assert set(ens["variant"]) == {"0.1"} and (ens["seeds"] == 3).all()
    verdict = dict(zip(ens["metric"], ens["verdict"]))
    assert verdict["ke_peak"] == "different"
    assert all(verdict[m] == "indistinguishable" for m in acc.METRICS if m != "ke_peak"), verdict
    peak = ens[ens["metric"] == "ke_peak"].iloc[0]
    assert peak["crown"] == 1 and peak["n"] == 3
    verdicts = pd.read_csv(written["verdicts_csv"])
    assert verdicts["failed"].tolist() == ["ke_peak"] and not verdicts["indistinguishable"].iloc[0]
    docs = written["docs_md"].read_text()
    assert "none of the 1 settings tested is statistically indistinguishable" in docs
    assert "the closest, different on ke_peak only, is dt_fraction = 0.1" in docs
    assert "5.0 s of CPU time (LIGGGHTS + post-processing) against 21.0 s" in docs and "4.2x faster" in docs
    assert "None of the 2 non-reference variants" in docs  # seed 1: nothing within 2 %
    assert written["png"].stat().st_size > 1000 and written["docs_png"].stat().st_size > 1000


def test_report_names_the_cheapest_indistinguishable_setting(tmp_path: Path) -> None:
    """Two members within the spread on every metric: the cheaper is named, with its speed-up."""
    setting = dict(acc.DEFAULTS)
    for k, f in ((1, 1.0), (2, 1.1), (3, 0.85)):
        ref, ref_crowns = _scaled(REF, REF_CROWNS, f)
        _write_run(tmp_path, f"fine/r=00{k}", ref, ref_crowns, 30.0)
        for key, cost, off in (("mid", 10.0, 0.001), ("coarse", 5.0, 0.002)):
            var, var_crowns = _scaled(REF, REF_CROWNS, f * (1 + off * (k - 2)))
            _write_run(tmp_path, f"{key}/r=00{k}", var, var_crowns, cost)
    variants = [(0.025, "fine", True), (0.05, "mid", False), (0.2, "coarse", False)]
    manifest = {"scene": "demo", "out": "study", "t_end": 0.05, "defaults": setting, "min_crown_grains": 20,
                "min_count": 100, "tolerance": 0.02, "realisations": 3,
                "variants": [{"family": "dt_fraction", "value": val, "setting": setting, "key": key,
                              "reference_key": "fine", "is_reference": is_ref, "seeds": [1, 2, 3]}
                             for val, key, is_ref in variants]}
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    written = acc.write_report(tmp_path / "manifest.json", tmp_path / "out", tmp_path / "docs", root=tmp_path)
    docs = written["docs_md"].read_text()
    assert ("2 of the 2 settings tested are statistically indistinguishable from their family's finest on "
            "every metric; the cheapest is dt_fraction = 0.2") in docs
    assert "5.0 s of CPU time (LIGGGHTS + post-processing) against 30.0 s for its family's finest: 6.0x faster" in docs
