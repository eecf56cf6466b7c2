"""Analysis protocol (MDAnalysis style), the analysis registry and the single-pass runner.

Every analysis is a subclass of :class:`AnalysisBase` in its own module of this package. It
declares, as class attributes,

* ``name``: the name scenes and the command line use;
* ``needs``: the dumps it reads (``"particles"``, ``"contacts"``); the scene switches a dump
  on only if a requested analysis needs it;
* ``requires``: other analyses a scene must also request with it;
* ``columns``: table name -> the :class:`~postproc.io.contract.Column` it produces (unit,
  meaning, dtype). The tables, their Parquet metadata, ``postproc/README.md``, the scene schema
  and the command line all read this declaration.

and implements ``_prepare(run)`` (once, before the first frame), ``_single_frame(state)`` (once
per frame, with the shared :class:`~postproc.state.FrameState`) and optionally ``_conclude()``.
Results are free-form (:class:`Results`); the per-frame table helper :meth:`AnalysisBase.record`
is offered, not imposed: rows given to it become ``results.crowns`` (arrays of shape
``(n_frames, n_crowns)``) and ``results.sample`` (shape ``(n_frames,)``); any other table an
analysis declares is a :class:`pandas.DataFrame` in ``results[table]``. Reading ``results``
before ``conclude`` raises :class:`ResultsNotReady` (freud style).

Defining a subclass with a ``name`` registers it (:data:`REGISTRY`); two analyses declaring the
same column of the same table is an error at import. Every module of this package is imported
by ``postproc/analysis/__init__.py``, so a new analysis is one new module.

The :class:`Runner` owns the only loop over frames: each frame is parsed once and the same
state object is given to every analysis.
"""

from __future__ import annotations

import itertools
import logging
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Iterable, Mapping

import numpy as np

from postproc.io.contract import Column
from postproc.settings import AnalysisSettings
from postproc.settings import resolve as resolve_settings
from postproc.state import FrameState

if TYPE_CHECKING:  # the run is only passed through here
    from postproc.run import Run

log = logging.getLogger(__name__)

#: Dumps an analysis can read.
PARTICLES, CONTACTS = "particles", "contacts"
#: Tables with one row per frame (sample) or per frame and crown (crowns): the runner's steps
#: and the crown geometry are their index columns.
FRAME_TABLES = ("crowns", "sample")
#: Index columns each table gets from the runner, not from an analysis.
INDEX_COLUMNS: dict[str, tuple[Column, ...]] = {
    "crowns": (
        Column("step", "step", "-", "int64", "time step (0 = projectile release)"),
        Column("time", "time", "s", "float64", "step * dt"),
        Column("crown", "crown", "-", "int64", "crown index k (h = k w)"),
        Column("r_inner", "r_inner", "m", "float64", "inner distance h = k w from the impact point"),
        Column("r_outer", "r_outer", "m", "float64", "outer distance (k + 1) w"),
    ),
    "sample": (
        Column("step", "step", "-", "int64", "time step (0 = projectile release)"),
        Column("time", "time", "s", "float64", "step * dt"),
    ),
    "projectile": (
        Column("step", "step", "-", "int64", "time step"),
        Column("time", "time", "s", "float64", "step * dt"),
    ),
    "peaks": (
        Column("crown", "crown", "-", "int64", "crown index k (h = k w)"),
        Column("r_inner", "r_inner", "m", "float64", "inner distance h = k w from the impact point"),
    ),
}
#: Products a scene may ask for that are not table analyses (made by their own commands),
#: with the dumps they read.
PRODUCTS: dict[str, frozenset[str]] = {"vtk": frozenset({PARTICLES, CONTACTS}),
                                       "render": frozenset({PARTICLES, CONTACTS})}


def column(name: str, unit: str, meaning: str, dtype: str = "float64") -> Column:
    """A table column (header = name: table columns come from no dump)."""
    return Column(name, name, unit, dtype, meaning)


class ResultsNotReady(RuntimeError):
    """Results were read before the analysis was concluded."""


class RegistryError(TypeError):
    """An analysis declaration conflicts with another one."""


class Results(dict):
    """Free-form results: a dict whose keys are also attributes (MDAnalysis style)."""

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError:
            raise AttributeError(f"no result '{key}'; results hold {sorted(self)}") from None

    def __setattr__(self, key: str, value: Any) -> None:
        self[key] = value


#: name -> analysis class, in definition order.
REGISTRY: dict[str, type[AnalysisBase]] = {}


def _register(cls: type[AnalysisBase]) -> None:
    if cls.name in REGISTRY or cls.name in PRODUCTS:
        raise RegistryError(f"analysis name '{cls.name}' of {cls.__module__}.{cls.__qualname__} "
                            f"is already taken")
    unknown = set(cls.needs) - {PARTICLES, CONTACTS}
    if unknown:
        raise RegistryError(f"analysis '{cls.name}': needs {sorted(unknown)}; allowed: "
                            f"{PARTICLES}, {CONTACTS}")
    for table, cols in cls.columns.items():
        taken = {c.name: "the index" for c in INDEX_COLUMNS.get(table, ())}
        for other in REGISTRY.values():
            taken.update({c.name: f"analysis '{other.name}'" for c in other.columns.get(table, ())})
        names = [c.name for c in cols]
        for name in names:
            if name in taken:
                raise RegistryError(f"analysis '{cls.name}': column '{name}' of table '{table}' "
                                    f"is already produced by {taken[name]}")
        if len(set(names)) != len(names):
            raise RegistryError(f"analysis '{cls.name}': a column of table '{table}' is declared twice")
        for c in cols:
            if c.dtype not in ("int64", "float64"):
                raise RegistryError(f"analysis '{cls.name}': column '{c.name}' has dtype "
                                    f"{c.dtype!r}; allowed: int64, float64")
    REGISTRY[cls.name] = cls


class _Rows:
    """Per-frame rows of one analysis, stored in growing numpy blocks (8 bytes per value).

    Same values and dtypes as stacking the rows at the end (``numpy.vstack`` of the crown rows,
    ``numpy.asarray(..., dtype=float)`` of the scalars), without keeping a Python dict and a
    small array per frame: the accumulated results stay a few bytes per value whatever the
    number of frames.
    """

    def __init__(self, scalar: bool) -> None:
        self.scalar = scalar
        self.keys: list[str] | None = None
        self.bufs: dict[str, np.ndarray] = {}
        self.n = 0

    def append(self, row: Mapping[str, Any]) -> None:
        if self.keys is None:
            self.keys = list(row)
            for key in self.keys:
                value = np.asarray(row[key], dtype=float if self.scalar else None)
                self.bufs[key] = np.empty((64,) + value.shape, dtype=value.dtype)
        elif list(row) != self.keys:
            raise ValueError(f"row keys {sorted(row)} differ from the first row's {sorted(self.keys)}")
        if self.n == len(next(iter(self.bufs.values()), ())):
            cap = max(64, int(self.n * 1.5))
            for key, buf in self.bufs.items():
                grown = np.empty((cap,) + buf.shape[1:], dtype=buf.dtype)
                grown[: self.n] = buf[: self.n]
                self.bufs[key] = grown
        for key in self.keys:
            value = row[key]
            buf = self.bufs[key]
            if not self.scalar:
                value = np.asarray(value)
                if value.shape != buf.shape[1:]:
                    raise ValueError(f"row '{key}' has shape {value.shape}, expected {buf.shape[1:]}")
                if not np.can_cast(value.dtype, buf.dtype, casting="safe"):
                    buf = buf.astype(np.result_type(buf.dtype, value.dtype))
                    self.bufs[key] = buf
            buf[self.n] = value
        self.n += 1

    def arrays(self) -> dict[str, np.ndarray]:
        if not self.keys:
            return {}
        return {key: self.bufs[key][: self.n] for key in self.keys}


class AnalysisBase:
    """Base class of the analyses (see the module docstring)."""

    name: ClassVar[str] = ""
    needs: ClassVar[frozenset[str]] = frozenset({PARTICLES, CONTACTS})
    requires: ClassVar[tuple[str, ...]] = ()
    columns: ClassVar[Mapping[str, tuple[Column, ...]]] = {}

    def __init_subclass__(cls, register: bool = True, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if register and cls.__dict__.get("name"):
            _register(cls)

    def __init__(self) -> None:
        self._results: Results | None = None
        self._crown_rows = _Rows(scalar=False)
        self._sample_rows = _Rows(scalar=True)
        self.context: Run | None = None

    def __getstate__(self) -> dict[str, Any]:
        # saved with a live checkpoint; the run is attached again at the resume
        state = dict(self.__dict__)
        state["context"] = None
        return state

    @property
    def results(self) -> Results:
        """Concluded results; raises :class:`ResultsNotReady` before :meth:`conclude`."""
        if self._results is None:
            raise ResultsNotReady(f"analysis '{self.name}': results are read before conclude() "
                                  "(run it with Runner.run first)")
        return self._results

    def prepare(self, context: Run) -> None:
        """Reset and prepare for a pass over the frames of ``context``."""
        self.context = context
        self._results = None
        self._crown_rows, self._sample_rows = _Rows(scalar=False), _Rows(scalar=True)
        self._prepare(context)

    def single_frame(self, state: FrameState) -> None:
        """Process one frame."""
        self._single_frame(state)

    def record(self, crowns: Mapping[str, Any] | None = None,
               sample: Mapping[str, Any] | None = None) -> None:
        """Table helper: this frame's crown rows (arrays of shape ``(n_crowns,)``) and sample
        values (scalars); call it once per frame with the same keys every time."""
        if crowns:
            self._crown_rows.append(crowns)
        if sample:
            self._sample_rows.append(sample)

    def conclude(self) -> None:
        """Stack the recorded rows into :attr:`results` and let the analysis finish."""
        res = Results()
        crowns, sample = self._crown_rows.arrays(), self._sample_rows.arrays()
        if crowns:
            res.crowns = crowns
        if sample:
            res.sample = sample
        self._conclude(res)
        self._results = res

    def table_columns(self, table: str) -> Any:
        """What this analysis produced for ``table``: a dict of arrays (frame tables) or a
        DataFrame; checked against the declared columns."""
        declared = [c.name for c in self.columns.get(table, ())]
        value = self.results.get(table)
        if value is None:
            if declared:
                raise ValueError(f"analysis '{self.name}' declares table '{table}' but produced none")
            return None
        produced = list(value.keys() if isinstance(value, dict) else value.columns)
        produced = [c for c in produced if c not in {i.name for i in INDEX_COLUMNS.get(table, ())}]
        if sorted(produced) != sorted(declared):
            extra = sorted(set(produced) - set(declared))
            missing = sorted(set(declared) - set(produced))
            raise ValueError(f"analysis '{self.name}', table '{table}': undeclared columns {extra}, "
                             f"declared but missing {missing}")
        return value

    # hooks -------------------------------------------------------------
    def _prepare(self, context: Run) -> None:
        pass

    def _single_frame(self, state: FrameState) -> None:
        raise NotImplementedError

    def _conclude(self, results: Results) -> None:
        pass


def table_analyses() -> tuple[str, ...]:
    """Names of the registered analyses, in definition order."""
    return tuple(REGISTRY)


def analysis_needs(name: str) -> frozenset[str]:
    """Dumps read by an analysis or product ``name``."""
    if name in PRODUCTS:
        return PRODUCTS[name]
    return REGISTRY[name].needs


def declared_columns(table: str) -> tuple[Column, ...]:
    """Every column of ``table``: its index columns, then each registered analysis's."""
    cols = list(INDEX_COLUMNS.get(table, ()))
    for cls in REGISTRY.values():
        cols.extend(cls.columns.get(table, ()))
    return tuple(cols)


def tables() -> tuple[str, ...]:
    """Names of the tables any registered analysis produces, frame tables first."""
    names = list(FRAME_TABLES)
    for cls in REGISTRY.values():
        names += [t for t in cls.columns if t not in names]
    return tuple(names)


def build(names: Iterable[str]) -> list[AnalysisBase]:
    """Instances of the named analyses; an unknown name is an error listing the known ones."""
    names = list(names)
    unknown = [n for n in names if n not in REGISTRY]
    if unknown:
        raise ValueError(f"unknown analyses {unknown}; choose from {', '.join(REGISTRY)}")
    return [REGISTRY[n]() for n in names]


class Runner:
    """The single loop over frames.

    Parameters
    ----------
    analyses : iterable of AnalysisBase
    progress : callable, optional
        Wraps the frame iterator (e.g. ``tqdm``); library code passes none.
    steps : sequence of int, optional
        Snapshot steps already recorded (a resumed live run).
    settings : AnalysisSettings, optional
        The definitions' choices (:mod:`postproc.settings`); default: :func:`postproc.settings.
        resolve` of the run (the configured settings, else the run's scene, else the defaults).
        Every frame state gets them, with the whole-sample mean Fn at release bound.

    Attributes
    ----------
    steps : numpy.ndarray
        After :meth:`run`: the steps of the snapshot frames, whose table rows were recorded.
    last_step : int or None
        Step of the last frame every analysis has processed.
    """

    def __init__(self, analyses: Iterable[AnalysisBase],
                 progress: Callable[[Iterable], Iterable] | None = None,
                 steps: Iterable[int] = (), settings: AnalysisSettings | None = None) -> None:
        self.analyses = list(analyses)
        self.settings = settings
        self.progress = progress
        self._steps: list[int] = [int(k) for k in steps]
        self.steps: np.ndarray | None = None
        self.last_step: int | None = None

    def snapshot_steps(self) -> np.ndarray:
        """Snapshot steps so far, int64."""
        return np.asarray(self._steps, dtype=np.int64)

    def run(self, states: Iterable[FrameState], context: Run, resume: bool = False) -> Runner:
        """Feed every state to every analysis, then conclude them all.

        ``resume``: the analyses carry the state of an interrupted pass (a live checkpoint);
        they are attached to ``context`` without being prepared again.
        """
        iterator = iter(self.progress(states) if self.progress is not None else states)
        # the first frame is read before the analyses are prepared: a live source finds the
        # impact point (and so the crowns and the release frame) on its first frames
        first = next(iterator, None)
        settings = self.settings if self.settings is not None else resolve_settings(context)
        if settings.release_mean_fn is None:
            release = getattr(context, "release", None) if first is not None else None
            if release is not None:
                settings = settings.bound(release.mean_fn)
        self.settings = settings
        for analysis in self.analyses:
            if resume:
                analysis.context = context
            else:
                analysis.prepare(context)
        n = 0
        for state in itertools.chain([] if first is None else [first], iterator):
            state.settings = settings
            if state.snapshot:
                self._steps.append(state.step)
            for analysis in self.analyses:
                analysis.single_frame(state)
            self.last_step = state.step
            n += 1
        for analysis in self.analyses:
            analysis.conclude()
        self.steps = self.snapshot_steps()
        log.info("analysed %d frames (%d snapshots) with %s", n, self.steps.size,
                 ", ".join(a.name for a in self.analyses))
        return self
