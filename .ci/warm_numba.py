"""Fill numba's on-disk cache with the compiled loops while CI lints (the tests find them compiled).

``python .ci/warm_numba.py kernel``: the batch kernel with its compiled laws (about 80 s of a core
in a fresh clone; without it both pytest workers compile it at once at their start).
``python .ci/warm_numba.py parts``: the dispatchers compiled apart from it (the dual QP, the numpy
policy loop's momentum rows, the MPC's compiled step that tests/control/test_mpc_kernel.py calls
alone, about 40 s), run beside the first on the other core, which lint leaves free after ~30 s.
A signature missed here is compiled by the first test that needs it, as before, so this changes
what is cached, never what is tested.
"""

from __future__ import annotations

import sys

import numpy as np

import biped_balance as bb
from biped_balance.control.strategies import StrategySettings, strategy_controller, strategy_law
from biped_balance.model.pushes import Push

params = bb.preset("nao")
s = StrategySettings()
common = dict(
    duration=0.05, dt=s.dt, pushes=[Push("impulse", 0.5, params.l1 + params.lc2)], criteria=s.criteria, band=s.band
)
x0 = np.zeros((1, 4))
(part,) = sys.argv[1:] or ["kernel"]
if part == "kernel":
    from biped_balance.sim.kernel import Imperfections, run_batch
    from biped_balance.sim.policy_loop import run_closed_loop

    lqr = strategy_controller("combined", params, s)
    for record in (False, True):
        run_batch(params, lqr, x0, record=record, **common)
        run_batch(params, lqr, x0, record=record, period=0.01, imperfections=Imperfections(), **common)
        for name in ("capture-point", "mpc"):
            run_closed_loop(params, strategy_law(name, params, s), x0, record=record, **common)
elif part == "parts":
    from biped_balance.control.dual_qp import prepare_qp, solve_dual_qp
    from biped_balance.control.mpc import build_mpc
    from biped_balance.control.mpc_kernel import memory_size, mpc_kernel_data
    from biped_balance.control.mpc_settings import MPCSettings
    from biped_balance.model.dynamics import param_vector
    from biped_balance.sim.kernel import compiled
    from biped_balance.sim.policy_loop import run_policy_batch

    run_policy_batch(params, strategy_law("capture-point", params, s), x0, period=0.01, compiled=False, **common)
    solve_dual_qp(prepare_qp(np.eye(2), np.eye(2)), np.ones(2), -np.ones(2) * 0.5, np.ones(2) * 0.5)
    data = mpc_kernel_data(build_mpc(params, MPCSettings()))
    memory = np.zeros((1, memory_size(data)))
    compiled().mpc(data, param_vector(params), x0.copy(), memory, np.zeros((1, 2)), np.zeros(1, dtype=np.int64))
else:
    sys.exit(f"part must be 'kernel' or 'parts', got {part!r}")
