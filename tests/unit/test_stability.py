"""The stability check tells a blown-up run from a damaged value (one line each)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from postproc.stability import CorruptValueError, UnstableRunError, check_sample_table


def _sample(n: int = 10) -> pd.DataFrame:
    """A stable run: 100 J in, shared between the projectile's and the grains' kinetic energy."""
    share = np.linspace(0.0, 1.0, n)
    return pd.DataFrame({"step": np.arange(n) * 100, "time": np.arange(n) * 1e-3,
                         "ek_material": 60.0 * share, "ek_projectile": 100.0 - 60.0 * share - 10.0 * share,
                         "es": 10.0 * share, "ep_gravity": np.zeros(n), "e_total": np.full(n, 100.0),
                         "e_input": np.full(n, 100.0), "n_particles": np.full(n, 50)})


def test_a_stable_run_passes():
    check_sample_table(_sample(), "run")


def test_one_damaged_value_between_finite_rows_is_a_corrupt_value_not_an_instability():
    sdf = _sample()
    sdf.loc[3, "ek_material"] = np.nan
    with pytest.raises(CorruptValueError) as err:
        check_sample_table(sdf, "results/x/impact")
    message = str(err.value)
    assert message == ("results/x/impact: corrupt value: ek_material is nan at step 300 (t = 0.003 s) while 6 later "
                       "rows are finite: a damaged dump or projectile.txt (disk, copy or hand edit), not a numerical "
                       "instability; run the impact again")
    assert "time step" not in message


def test_energy_that_stays_non_finite_is_an_instability():
    sdf = _sample()
    sdf.loc[6:, "e_total"] = np.inf
    with pytest.raises(UnstableRunError, match=r"numerically unstable: non-finite energy at step 600 .* reduce the time"):
        check_sample_table(sdf, "run")
