"""postproc/analysis/base.py: results are refused before the run concludes."""

from __future__ import annotations

import pytest

from postproc.analysis.base import ResultsNotReady
from postproc.analysis.events import Events


def test_results_before_conclude_raise():
    with pytest.raises(ResultsNotReady, match="before conclude"):
        _ = Events().results
