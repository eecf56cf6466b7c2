"""Per-frame analyses fed by one :class:`~postproc.analysis.base.Runner` pass."""
