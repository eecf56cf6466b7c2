"""Analysis settings: the scene's ``analysis:`` keys, the choices of definition the analyses follow.

=====================  =========  ==========================================================
key                    default    meaning
=====================  =========  ==========================================================
``crowns``             ``bed``    ``bed``: crowns hold bed grains only, ejected grains (see
                                  :mod:`postproc.analysis.ejecta`) are in no crown (crown
                                  code :data:`postproc.geometry.EJECTED`); ``distance``: every
                                  grain in the crown of its centre (the old assignment)
``strong_threshold``   ``sample`` the normal force separating strong from weak contacts:
                                  ``sample``: mean Fn of the whole sample's grain-grain
                                  contacts at each frame; ``crown``: mean Fn of the grain-grain
                                  contacts of the contact's own crown at each frame;
                                  ``release``: the whole-sample mean at release, fixed
``opening_gap_rm``     ``0.01``   [Rm] a contact that left the contact list counts as a *real*
                                  opening once the gap between its grains exceeds this
``onset_fraction``     ``0.1``    [-] a crown's KE onset: first time its KE reaches this
                                  fraction of its peak (front speed from onsets)
``front_min_grains``   ``10``     [-] crowns fitted by the front speed hold at least this many
                                  grains (crown 0 is never fitted)
=====================  =========  ==========================================================

The settings travel as the crown width does: scene key -> ``workflows/rules/common.smk``
(``analysis_settings``) -> ``--settings JSON`` of ``postproc analyse`` / ``postproc live`` ->
:func:`configure` (inherited by the live mode's forked processes); without it, a run folder's
``run.json`` scene gives them (:func:`resolve`), else the defaults. The :class:`~postproc.analysis.
base.Runner` resolves them once per pass and gives them to every frame state.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Mapping

CROWN_MODES = ("bed", "distance")
THRESHOLDS = ("sample", "crown", "release")


@dataclass(frozen=True)
class AnalysisSettings:
    crowns: str = "bed"
    strong_threshold: str = "sample"
    opening_gap_rm: float = 0.01
    onset_fraction: float = 0.1
    front_min_grains: int = 10
    #: whole-sample mean Fn at release, N (bound by the Runner; used by ``release``)
    release_mean_fn: float | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.crowns not in CROWN_MODES:
            raise ValueError(f"analysis.crowns = {self.crowns!r}: choose from {', '.join(CROWN_MODES)}")
        if self.strong_threshold not in THRESHOLDS:
            raise ValueError(f"analysis.strong_threshold = {self.strong_threshold!r}: choose from "
                             f"{', '.join(THRESHOLDS)}")
        if not self.opening_gap_rm >= 0:
            raise ValueError(f"analysis.opening_gap_rm = {self.opening_gap_rm}: must be >= 0")
        if not 0 < self.onset_fraction < 1:
            raise ValueError(f"analysis.onset_fraction = {self.onset_fraction}: must be in (0, 1)")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None) -> AnalysisSettings:
        values = dict(values or {})
        known = {f for f in cls.__dataclass_fields__ if f != "release_mean_fn"}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown analysis settings {sorted(unknown)}; known: {sorted(known)}")
        return cls(**values)

    def public(self) -> dict[str, Any]:
        """The scene keys (without the bound release value)."""
        out = asdict(self)
        out.pop("release_mean_fn")
        return out

    def bound(self, release_mean_fn: float) -> AnalysisSettings:
        return replace(self, release_mean_fn=float(release_mean_fn))


DEFAULT = AnalysisSettings()
_configured: AnalysisSettings | None = None


def configure(values: Mapping[str, Any] | str | AnalysisSettings | None) -> AnalysisSettings | None:
    """Set (or, with None, clear) the process-wide settings; a JSON string is accepted."""
    global _configured
    if isinstance(values, str):
        values = json.loads(values)
    _configured = (values if isinstance(values, AnalysisSettings) or values is None
                   else AnalysisSettings.from_mapping(values))
    return _configured


def resolve(context: Any = None) -> AnalysisSettings:
    """The configured settings, else the ``analysis:`` keys of the run's recorded scene, else
    the defaults."""
    if _configured is not None:
        return _configured
    info = getattr(context, "info", None) or {}
    scene = info.get("scene") or {}
    return AnalysisSettings.from_mapping(scene.get("analysis")) if scene.get("analysis") else DEFAULT
