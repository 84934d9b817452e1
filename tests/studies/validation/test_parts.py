"""The validation protocol's helpers: finite numbers, return times, peak torques, the paper's sampled design."""

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from biped_balance.studies.validation.parts import finite_or_none, paper_r_radius, peak_torque, return_to


def test_finite_or_none():
    assert finite_or_none(None) is None and finite_or_none(math.nan) is None and finite_or_none(math.inf) is None
    value = finite_or_none(np.float64(0.5))
    assert value == 0.5 and type(value) is float


def test_return_to_a_reference_within_the_band():
    t = np.arange(5) * 0.1
    q = np.array([[0.3, 0.0], [0.2, 0.0], [0.11, 0.02], [0.105, 0.0], [0.1, 0.0]])
    assert return_to(t, q, 0.01, reference=[0.1, 0.0]) == pytest.approx(0.3)  # after the last sample outside
    assert return_to(t, q, 0.01) is None  # about 0 it never settles
    assert return_to(t, q, 0.5) == 0.0


def test_peak_torque_per_joint():
    assert peak_torque(np.array([[1.0, -3.0], [-2.0, 0.5]])) == [2.0, 3.0]


def test_the_papers_design_is_unstable_sampled_at_the_dcm_period():
    # R = 1e-11 is the paper's continuous design; held over NAO's 10 ms DCM period it diverges.
    assert paper_r_radius("paper-mid", 0.01) > 1.0
    assert paper_r_radius("paper-mid", 1e-5) < paper_r_radius("paper-mid", 0.01)
