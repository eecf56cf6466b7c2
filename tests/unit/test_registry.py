"""The analysis registry: declarations drive the tables, the scene checks and the docs."""

from __future__ import annotations

import numpy as np
import pytest

import postproc.analysis  # noqa: F401
from postproc.analysis.base import (
    REGISTRY,
    AnalysisBase,
    RegistryError,
    ResultsNotReady,
    Runner,
    build,
    column,
    declared_columns,
)
from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import Crowns, ImpactPoint
from postproc.pipeline import assemble
from postproc.run import Run
from postproc.scene import SceneError, analysis_names, check_semantics, output_switches
from postproc.tables import column_docs, markdown_docs


def _frame(step: int, x: float = 0.5) -> tuple[ParticleFrame, ContactFrame]:
    n = 2
    p = ParticleFrame(step, np.array([1, 2]), np.array([1, 1]), np.full(n, 0.5), np.ones(n),
                      np.array([x, x + 2.0]), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                      np.zeros(n), np.zeros(n))
    return p, ContactFrame.empty(step)


def _run(n_frames: int = 3) -> Run:
    crowns = Crowns(ImpactPoint(0.0, 0.0, 0, "test"), 1.0, 4)
    return Run.from_frames([_frame(k) for k in range(n_frames)], {}, 0.5, crowns=crowns)


def test_every_registered_analysis_declares_what_it_produces():
    """Each analysis's declared columns are exactly the ones it produces on a real pass."""
    names = ["coordination", "networks", "events", "ejecta"]
    objs = build(names)
    run = _run()
    Runner(objs).run(run.frames(), run)
    tables = assemble(run, np.arange(3), objs)
    assert set(tables) == {"crowns", "sample"}
    assert len(tables["crowns"]) == 3 * 4
    for a in objs:
        for table, cols in a.columns.items():
            assert {c.name for c in cols} <= set(tables[table].columns)


def test_a_column_declared_twice_is_refused_at_definition():
    with pytest.raises(RegistryError, match="column 'z' of table 'crowns' is already produced by "
                                            "analysis 'coordination'"):
        class Clash(AnalysisBase):  # noqa: F841
            name = "clash_test"
            columns = {"crowns": (column("z", "-", "again"),)}
    assert "clash_test" not in REGISTRY


def test_an_index_column_and_a_taken_name_are_refused():
    with pytest.raises(RegistryError, match="'step' .* by the index"):
        class Step(AnalysisBase):  # noqa: F841
            name = "step_test"
            columns = {"sample": (column("step", "-", "again"),)}
    with pytest.raises(RegistryError, match="name 'energies' .* already taken"):
        class Again(AnalysisBase):  # noqa: F841
            name = "energies"


def test_undeclared_output_is_an_error_and_results_are_guarded():
    class Sloppy(AnalysisBase, register=False):
        name = "sloppy"
        columns = {"sample": (column("a", "-", "declared"),)}

        def _single_frame(self, s):
            self.record(sample={"a": 1.0, "b": 2.0})

    obj = Sloppy()
    with pytest.raises(ResultsNotReady):
        obj.results  # noqa: B018
    run = _run()
    Runner([obj]).run(run.frames(), run)
    with pytest.raises(ValueError, match=r"undeclared columns \['b'\]"):
        assemble(run, np.arange(3), [obj])


def test_unknown_analysis_lists_the_registered_names():
    with pytest.raises(ValueError, match="choose from coordination, ejecta, energies"):
        build(["energy"])


def test_scene_names_docs_and_switches_follow_the_registry():
    assert analysis_names() == [*REGISTRY, "vtk", "render"]
    # each declared column is documented, with its unit, in the tables and the README section
    docs = markdown_docs()
    for table in ("crowns", "sample", "projectile"):
        for c in declared_columns(table):
            assert column_docs(table)[c.name].unit == c.unit
            assert f"| `{c.name}` | {c.unit} |" in docs
    assert output_switches(["projectile"]) == {"DUMP_PARTICLES": 0, "DUMP_CONTACTS": 0}
    assert output_switches(["ejecta"]) == {"DUMP_PARTICLES": 1, "DUMP_CONTACTS": 1}
    # live: the analyses read LIGGGHTS's memory; only the products need dumps
    assert output_switches(["ejecta"], live=True) == {"DUMP_PARTICLES": 0, "DUMP_CONTACTS": 0}
    assert output_switches(["ejecta", "render"], live=True) == {"DUMP_PARTICLES": 1, "DUMP_CONTACTS": 1}


def test_requires_is_checked_for_scenes(tmp_path):
    from postproc.scene import resolve_scene

    (tmp_path / "_base.yaml").write_text((__import__("pathlib").Path("workflows/scenes/_base.yaml")).read_text())
    (tmp_path / "s.yaml").write_text("analyses: [events]\n")
    scene = resolve_scene(tmp_path / "s.yaml")
    with pytest.raises(SceneError, match="'events' needs 'networks' in the same list"):
        check_semantics(scene, "s.yaml")
