"""MPC settings: bad values are refused with the field's name."""

from __future__ import annotations

import pytest

from biped_balance.control.analysis import DesignError
from biped_balance.control.mpc_settings import MPCSettings


def test_bad_settings_are_refused():
    with pytest.raises(DesignError, match="horizon"):
        MPCSettings(horizon=0)
    with pytest.raises(DesignError, match="delay"):
        MPCSettings(delay=2)
    with pytest.raises(DesignError, match="friction"):
        MPCSettings(friction="coulomb")
