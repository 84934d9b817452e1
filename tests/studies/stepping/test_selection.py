"""The strategy-selection map: classes ordered by push, thresholds from the in-place and stepping limits."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.model.lip import stepping_limits
from biped_balance.model.params import PRESETS, ParameterError
from biped_balance.studies.stepping.selection import STRATEGY_CLASSES, InPlaceLimits, in_place_limits, selection_map

NAO = PRESETS["nao"]
TRUNK = NAO.l1 + NAO.lc2


def test_selection_map_orders_the_strategies() -> None:
    heights = (0.15, TRUNK, 0.45)
    in_place = InPlaceLimits(
        heights=heights, ankle=(1.0, 0.5, 0.4), ankle_hip=(1.5, 0.9, 0.8), direction=-1, source="test"
    )
    m = selection_map(NAO, in_place, np.linspace(0, 3, 61))
    assert m.classes.shape == (3, 61)
    assert np.all(np.diff(m.classes, axis=1) >= 0)  # a bigger push never needs less
    assert np.all(np.diff(m.thresholds, axis=1) >= 0)
    assert_allclose(m.thresholds[:, 0], in_place.ankle)
    assert m.classes[1, 0] == 0 and m.classes[1, -1] == STRATEGY_CLASSES.index("fall")
    steps = [s for s in stepping_limits(NAO, heights) if s.direction == -1]
    assert_allclose(m.thresholds[:, 2], [max(s.stepping[0], h) for s, h in zip(steps, in_place.ankle_hip, strict=True)])


def test_bad_input() -> None:
    with pytest.raises(ParameterError, match="heights must increase"):
        InPlaceLimits(heights=(0.3, 0.2), ankle=(1.0, 1.0), ankle_hip=(1.0, 1.0), direction=1, source="test")
    in_place = InPlaceLimits(heights=(0.3,), ankle=(1.0,), ankle_hip=(1.0,), direction=1, source="test")
    with pytest.raises(ParameterError, match="impulses"):
        selection_map(NAO, in_place, [-1.0, 1.0])
    with pytest.raises(ParameterError, match="no ankle\\+hip strategy"):
        in_place_limits(NAO, [TRUNK], ankle_hip=())
