"""The sagittal foot: its dimensions and mass within physical ranges."""

import dataclasses
import math

import pytest

from biped_balance.model.foot import MAX_FOOT_MASS, MAX_FOOT_SIZE
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import ParameterError


@pytest.mark.parametrize("field", ["toe", "heel", "sole_height", "width"])
@pytest.mark.parametrize("value", [0.0, -0.01, MAX_FOOT_SIZE * 1.01, 1e308])
def test_a_sole_dimension_outside_its_range_is_refused(field, value):
    assert getattr(dataclasses.replace(NAO_FOOT, **{field: MAX_FOOT_SIZE}), field) == MAX_FOOT_SIZE
    with pytest.raises(ParameterError, match=f"foot {field} must be"):
        dataclasses.replace(NAO_FOOT, **{field: value})


@pytest.mark.parametrize("change", [{"com_x": 1e308}, {"com_z": -3.0}, {"mass": MAX_FOOT_MASS * 2}, {"mass": math.inf}])
def test_a_foot_com_or_mass_outside_its_range_is_refused(change):
    (field,) = change
    with pytest.raises(ParameterError, match=f"foot {field} must be"):
        dataclasses.replace(NAO_FOOT, **change)
