"""The lazy import of the QP solver DAQP: the module itself, a QP it solves, one error naming the extra."""

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_balance.control import qp


def test_import_daqp_is_the_installed_module_and_solves_a_box_qp():
    daqp = qp.import_daqp()
    assert daqp is sys.modules["daqp"] and qp.import_daqp() is daqp
    # min 1/2 x'Hx + f'x with a diagonal H in a box: the unconstrained minimiser -f/h clipped to the box
    h = np.array([2.0, 0.5, 4.0])
    f = np.array([-1.0, 3.0, 8.0])
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([0.25, 1.0, 1.0])
    x, fval, flag, _ = daqp.solve(np.diag(h), f, np.eye(3), hi, lo)
    assert flag == 1
    expected = np.clip(-f / h, lo, hi)  # [0.5 -> 0.25, -6 -> -1, -2 -> -1]
    assert_allclose(expected, [0.25, -1.0, -1.0], rtol=0, atol=0)
    assert_allclose(x, expected, rtol=0, atol=1e-12)
    assert_allclose(fval, 0.5 * expected @ (h * expected) + f @ expected, rtol=1e-12, atol=1e-12)


def test_missing_daqp_is_one_import_error_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "daqp", None)  # "import daqp" now fails as if not installed
    with pytest.raises(ImportError) as info:
        qp.import_daqp()
    assert type(info.value) is ImportError  # not the ModuleNotFoundError of the import itself
    message = str(info.value)
    assert "DAQP" in message and "'biped-balance[mpc]'" in message and "pip install daqp" in message
    # one error: the import's own traceback is not chained onto it
    assert info.value.__cause__ is None and info.value.__suppress_context__


def test_importing_the_package_does_not_import_daqp():
    code = (
        "import sys, biped_balance, biped_balance.control.qp as qp\n"
        "before = 'daqp' in sys.modules\n"
        "qp.import_daqp()\n"
        "print(before, 'daqp' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["False", "True"]
