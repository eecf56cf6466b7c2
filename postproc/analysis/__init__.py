"""Per-frame analyses fed by one :class:`~postproc.analysis.base.Runner` pass.

Every module of this package but ``base`` defines analyses; importing the package imports them
all, which registers them (:data:`postproc.analysis.base.REGISTRY`). A new analysis is a new
module here: nothing else needs editing.
"""

from __future__ import annotations

import importlib
import pkgutil

for _module in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    if _module != "base" and not _module.startswith("_"):
        importlib.import_module(f"{__name__}.{_module}")
