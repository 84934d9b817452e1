"""The QP solver of the policies: DAQP, imported where it is first needed.

DAQP (Arnström, Bemporad, Axehill, "A dual active-set solver for embedded
quadratic programming using recursive LDL' updates", IEEE TAC 67(8), 2022)
solves the MPC's condensed QP (:mod:`biped_balance.control.mpc_policy`).  The
capture-point controller's two-torque QP no longer needs it (solved exactly by
:func:`biped_balance.control.momentum.qp2_terms`, compiled into the kernel).
It is imported lazily, so that a plain import of the package does not need it
and a missing install is one error naming the extra.
"""

from __future__ import annotations

from typing import Any

__all__ = ["import_daqp"]


def import_daqp() -> Any:
    """The ``daqp`` module.

    Raises
    ------
    ImportError
        DAQP is not installed; the message names the extra (``biped-balance[mpc]``).
    """
    try:
        import daqp
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the MPC needs the QP solver DAQP, a dependency of biped-balance: "
            "pip install 'biped-balance[mpc]' (or pip install daqp)"
        ) from None
    return daqp
