"""The validation's spec: checked on construction, one line naming the field and its range."""

import pytest

pytest.importorskip("mujoco")

from biped_balance.model.params import ParameterError
from biped_balance.studies.validation.parts import IMPULSES
from biped_balance.studies.validation.study import PAPER_DURATION, ValidationSpec


def test_the_default_spec_is_the_protocol_on_nao_v5():
    spec = ValidationSpec()
    assert (spec.period, spec.duration, spec.delay, spec.paper_duration, spec.policies) == (
        0.01,
        3.0,
        0,
        PAPER_DURATION,
        True,
    )
    assert spec.impulses == IMPULSES
    assert ValidationSpec(period=0.012, impulses=[1, 2.5]).impulses == (1, 2.5)  # any sequence, kept as a tuple


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"period": 0.0015}, "period must be a whole number of 1 ms steps"),
        ({"period": 0.0}, "period must be finite and > 0"),
        ({"period": float("nan")}, "period must be finite"),
        ({"duration": -1.0}, "duration must be finite and > 0"),
        ({"paper_duration": float("inf")}, "paper_duration must be finite"),
        ({"delay": -1}, "delay must be a whole number of periods >= 0"),
        ({"delay": 1.5}, "delay must be a whole number"),
        ({"delay": True}, "delay must be a whole number"),
        ({"impulses": ()}, "impulses must be one or more finite"),
        ({"impulses": (1.0, float("nan"))}, "impulses must be one or more finite"),
    ],
)
def test_a_bad_field_is_one_line_naming_it(changes, needle):
    with pytest.raises(ParameterError, match=needle) as info:
        ValidationSpec(**changes)
    assert "\n" not in str(info.value)
