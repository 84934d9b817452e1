"""Hostile numbers and files on the command line: one line naming the value, exit 2, nothing written.

Each case fails before anything is computed (fast), so the suite runs them all.  ``{in}`` in an
argument is the folder of the hostile input files (:func:`inputs`); the command runs in an empty
folder that must stay empty.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

PARAMS = [
    (["design", "--param", "l1=1e308"], "l1 (leg length) must be within [0.001, 100] m (got 1e+308)"),
    (["design", "--param", "m1=1e300"], "m1 (leg mass) must be within [0.001, 10000] kg (got 1e+300)"),
    (["design", "--param", "m2=1e-300"], "m2 (trunk mass) must be within [0.001, 10000] kg (got 1e-300)"),
    (["design", "--param", "J1=1e308"], "J1 (leg inertia about its CoM) must be within [0, 1e+07] kg·m²"),
    (["design", "--param", "alpha=0"], "alpha (tanh sharpness) must be within (0, 1e+06] s/rad"),
    (["strategies", "--param", "g=0"], "--param g=0: g must be >= 0.1 m/s²"),
    (["simulate", "--param", "g=1e-300"], "--param g=1e-300: g must be >= 0.1 m/s²"),
    (["basin", "--param", "v1=1e308"], "v1 (ankle viscous friction) must be within [0, 1e+06] N·m·s/rad"),
]
"""(argv, a piece of the one error line: the field or option, what is allowed, the value)."""


@pytest.fixture
def inputs(tmp_path: Path) -> Path:
    """A folder of hostile input files: binary, empty, deeply nested, wrong types."""
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "binary.json").write_bytes(bytes(range(256)) * 4)
    (folder / "empty.json").write_text("", encoding="utf-8")
    (folder / "deep.json").write_text('{"records": ' + "[" * 10_000 + "]" * 10_000 + "}", encoding="utf-8")
    (folder / "int-records.json").write_text(json.dumps({"records": [1, 2]}), encoding="utf-8")
    (folder / "null-records.json").write_text(json.dumps({"records": [None]}), encoding="utf-8")
    return folder


@pytest.fixture
def refused(usage_error, inputs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """``refused(argv, needle)``: exit 2, one line with ``needle``, and nothing written."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)

    def check(argv: list[str], needle: str) -> None:
        usage_error([a.replace("{in}", str(inputs)) for a in argv], needle)
        assert list(work.iterdir()) == [], "a refused command wrote files"

    return check


@pytest.mark.parametrize("argv, needle", PARAMS)
def test_a_parameter_out_of_its_physical_range_is_named(refused, argv, needle):
    refused(argv, needle)
