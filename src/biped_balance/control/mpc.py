"""Constrained linear MPC at the controller period (NAO's DCM cycle, 10 ms): the condensed QP.

The plant is the two-link pendulum linearised at upright
(:func:`biped_balance.model.linearize.linearize`, ``model="physical"``),
sampled with zero-order hold (:func:`biped_balance.control.dlqr.zoh`).  At
every control instant the MPC solves, from the measured (or predicted) state
``x_0``::

    min  sum_{k<N} x_k' Q x_k + u_k' R u_k + x_N' P x_N  (+ L1 penalty on soft violations)
    s.t. x_{k+1} = Ad x_k + Bd u_k
         |u_k| <= torque limit                                     (hard, simple bounds)
         CoP(x_j, u_k) inside the support, shrunk by a margin      (j = k, k + 1; k = 0 … N-1)
         |Fx(x_j, u_k)| <= mu Fz0                                   (friction cone)
         |dq_k| <= velocity limit, q_k inside the joint range       (k = 1 … N)

``P`` is the discrete LQR's Riccati solution (DARE, :func:`dlqr_gain`) for the
same ``Q``, ``R``, so that with no constraint active the first move is the
discrete LQR's, ``u_0 = -K x_0`` (dynamic programming; the tests check it to
1e-9).  The CoP and ground force are the exact first-order expansions of
:func:`biped_balance.model.contact.foot_wrench_terms` about upright (the same
route as :func:`biped_balance.model.contact.cop_ankle_bounds`, plus the dynamic
term ``-h Fx / Fz``), linear in ``(x_k, u_k)``.

Formulation: condensed (the states eliminated), so that the QP has the
``N m`` inputs as its only variables and a constant Hessian and constraint
matrix: only the linear term and the bounds move with ``x_0``.  This module
builds it (:func:`build_mpc` -> :class:`MPC`); its settings are
:class:`~biped_balance.control.mpc_settings.MPCSettings`, and
:mod:`biped_balance.control.mpc_policy` solves it with DAQP in closed loop
(:class:`~biped_balance.control.mpc_policy.MPCSolver`,
:class:`~biped_balance.control.mpc_policy.MPCPolicy`).

Delay: with ``delay=1`` the controller measures the state one period late and
predicts it forward with the input it applied meanwhile,
``x_0 = Ad x_meas + Bd u_prev`` (a Smith-predictor-like prediction on the
model), before solving.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_balance.control.analysis import weight_matrix, zoh
from biped_balance.control.dlqr import dlqr_gain
from biped_balance.control.mpc_settings import MPCSettings
from biped_balance.model.contact import Stance, foot_wrench_terms
from biped_balance.model.dynamics import FloatArray, accel_terms, param_vector
from biped_balance.model.foot import Foot
from biped_balance.model.linearize import LinearModel, assemble, stiffness_physical
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.params import TwoLinkParams

if TYPE_CHECKING:
    from biped_balance.control.mpc_policy import MPCSolver

__all__ = ["MPC", "build_mpc", "linear_contact_rows", "mpc_model", "prediction_matrices"]

_KINDS: tuple[str, ...] = ("cop", "friction", "velocity", "joint")


def mpc_model(params: TwoLinkParams, settings: MPCSettings) -> LinearModel:
    """The physical linearisation with the prediction model's friction slope (both torques).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    settings : MPCSettings
        The MPC's settings (its ``friction`` and ``actuation``).

    Returns
    -------
    LinearModel
        The prediction model.
    """
    slope = params.alpha if settings.friction == "tangent" else 0.0
    return assemble(
        params,
        actuation=settings.actuation,
        G=stiffness_physical(params),
        friction_slope=slope,
        diagonal_minv_f=False,
        model="physical" if settings.friction == "tangent" else "physical-viscous",
    )


def linear_contact_rows(model: LinearModel, foot: Foot = NAO_FOOT) -> tuple[FloatArray, float, FloatArray, float]:
    """First-order CoP and horizontal ground force about upright, affine in ``(x, u)``.

    Returns ``(cop_row, cop_offset, fx_row, fz0)``: ``cop ≈ cop_row @ [x, u] +
    cop_offset`` (m) and ``Fx ≈ fx_row @ [x, u]`` (N), rows of shape (6,), and
    the static normal force ``Fz0`` (N).  Expands
    :func:`biped_balance.model.contact.foot_wrench_terms` with the model's
    accelerations ``ddq = (A x + B_torque u)[2:]``; ``Fz`` is constant to first
    order (its changes are quadratic in the velocities and angles).

    Parameters
    ----------
    model : LinearModel
        The prediction model.
    foot : Foot
        The feet; NAO V5's by default.

    Returns
    -------
    cop_row : ndarray, shape (6,)
        CoP per unit of ``[x, u]``, m per unit.
    cop_offset : float
        CoP at ``x = 0, u = 0``, m.
    fx_row : ndarray, shape (6,)
        Horizontal ground force per unit of ``[x, u]``, N per unit.
    fz0 : float
        Static normal force, N.
    """
    p = model.params
    lever = np.array([p.m1 * p.lc1 + p.m2 * (p.l1 + p.lc2), p.m2 * p.lc2])
    ddq = np.hstack([model.A[2:], model.B_torque[2:]])  # (2, 6)
    fx_row = lever @ ddq
    fz0 = (p.m1 + p.m2 + foot.mass) * p.g
    tau_net = np.zeros(6)
    tau_net[4] = 1.0
    tau_net[2] = -model.F[0, 0]  # linear friction of the model at the ankle
    cop_row = (-foot.sole_height * fx_row - tau_net) / fz0
    return cop_row, foot.mass * p.g * foot.com_x / fz0, fx_row, fz0


@dataclass(frozen=True, eq=False)
class MPC:
    """A built MPC: the condensed QP's constant data and the discrete LQR it extends.

    Attributes
    ----------
    settings : MPCSettings
    params : TwoLinkParams
    model : LinearModel
        The prediction model (both torques in ``B_torque``).
    Ad : ndarray (4, 4)
    Bd : ndarray (4, nu)
        ZOH input matrix of the MPC's inputs.
    Bd_torque : ndarray (4, 2)
        ZOH input matrix of both torques (for the delay prediction).
    inputs : ndarray of int (nu,)
        Which torques (0 ankle, 1 hip) the inputs are.
    K : ndarray (2, 4)
        Discrete LQR gain for the same Q, R (rows of unused torques zero).
    P : ndarray (4, 4)
        DARE solution, the terminal weight.
    H : ndarray (N nu, N nu)
        Hessian of the condensed cost ``U' H U / 2 + (F x0)' U``.
    F : ndarray (N nu, 4)
    unconstrained : ndarray (N nu, 4)
        ``-H^-1 F``: the unconstrained optimum per unit x0.
    G : ndarray (rows, N nu)
        Constraint rows ``lower - Gx x0 <= G U <= upper - Gx x0``, each scaled to unit norm.
    Gx : ndarray (rows, 4)
    lower, upper : ndarray (rows,)
    kind : ndarray of int (rows,)
        Index into ``("cop", "friction", "velocity", "joint")`` per row.
    stage : ndarray of int (rows,)
        Prediction step k of each row (the input it constrains for contact rows).
    row_state : ndarray of int (rows,)
        The predicted state j a contact row evaluates (k or k + 1).
    row_scale : ndarray (rows,)
        The factor that brought each row to unit norm.
    row_x, row_u : ndarray (rows, 4), (rows, nu)
        Each row before scaling as a form of the predicted state ``x_j`` (``j = row_state``) and of the
        inputs ``u_k`` of its stage (``k = stage``; zero for the state rows):
        ``G = row_scale (row_x Gamma_j + row_u u_k)``, ``Gx = row_scale row_x Phi_j``.
    Phi, Gamma : ndarray (N+1, 4, 4), (N+1, 4, N nu)
        Prediction ``x_k = Phi_k x0 + Gamma_k U``.
    foot : Foot
    friction_limit : float
        Fraction of ``Fz`` the friction rows allow (margin included).
    u_max : ndarray (N nu,)
        Torque bound per input variable, N·m.
    cop_rows : ndarray (N, N nu), cop_x : ndarray (N, 4), cop_offset : float
        Predicted CoP at steps 0 … N-1: ``cop_rows @ U + cop_x @ x0 + cop_offset``, m.
    cop_bounds : tuple of 2 floats
        The tightened support interval the CoP rows enforce, m.
    """

    settings: MPCSettings
    params: TwoLinkParams
    model: LinearModel
    Ad: FloatArray
    Bd: FloatArray
    Bd_torque: FloatArray
    inputs: NDArray[np.intp]
    K: FloatArray
    P: FloatArray
    H: FloatArray
    F: FloatArray
    unconstrained: FloatArray
    G: FloatArray
    Gx: FloatArray
    lower: FloatArray
    upper: FloatArray
    kind: NDArray[np.intp]
    stage: NDArray[np.intp]
    row_state: NDArray[np.intp]
    row_scale: FloatArray
    row_x: FloatArray
    row_u: FloatArray
    Phi: FloatArray
    Gamma: FloatArray
    foot: Foot
    friction_limit: float
    u_max: FloatArray
    cop_rows: FloatArray
    cop_x: FloatArray
    cop_offset: float
    cop_bounds: tuple[float, float]

    @property
    def horizon(self) -> int:
        """N, periods."""
        return self.settings.horizon

    def lqr_torque(self, x: ArrayLike) -> FloatArray:
        """The discrete LQR's ``-K x``, clipped to the torque limit, (..., 2) N·m.

        Parameters
        ----------
        x : array_like, shape (..., 4)
            States, rad and rad/s.

        Returns
        -------
        ndarray, shape (..., 2)
            Torques, N·m.
        """
        u = -np.asarray(x, dtype=np.float64) @ self.K.T
        lim = np.asarray(self.settings.torque_limit)
        return np.clip(u, -lim, lim)

    def first_move(self, U: FloatArray) -> FloatArray:
        """The torques (..., 2) of the first input block of ``U`` (..., N nu).

        Parameters
        ----------
        U : ndarray, shape (..., N nu)
            Input sequences over the horizon (``nu`` actuated torques per stage), N·m.

        Returns
        -------
        ndarray, shape (..., 2)
            Ankle and hip torques of the first stage, N·m (0 for an unactuated joint).
        """
        u = np.zeros((*U.shape[:-1], 2))
        u[..., self.inputs] = U[..., : self.inputs.size]
        return u

    def predict(self, x_meas: ArrayLike, u_prev: ArrayLike) -> FloatArray:
        """The state the MPC starts from: ``x_meas`` or, with a delay, ``Ad x_meas + Bd u_prev``.

        Parameters
        ----------
        x_meas : array_like, shape (..., 4)
            Measured states, rad and rad/s.
        u_prev : array_like, shape (..., 2)
            Torques applied over the coming period, N·m (used with a delay only).

        Returns
        -------
        ndarray, shape (..., 4)
            The start states, rad and rad/s.
        """
        x = np.asarray(x_meas, dtype=np.float64)
        if self.settings.delay == 0:
            return x
        return x @ self.Ad.T + np.asarray(u_prev, dtype=np.float64) @ self.Bd_torque.T

    def row_bounds(self, x0: FloatArray, guess: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """Bounds (lower, upper) on ``G U`` for start states ``x0`` (b, 4), each (b, rows).

        With ``settings.contact_correction`` and a ``guess`` (b, N nu) of the
        input sequence, the contact rows are shifted by the nonlinear model's
        residual along the guessed trajectory (see :class:`MPCSettings`).

        Parameters
        ----------
        x0 : ndarray, shape (b, 4)
            Start states, rad and rad/s.
        guess : ndarray, shape (b, N nu), optional
            Guessed input sequences, N·m, for the contact correction.

        Returns
        -------
        lower, upper : ndarray, shape (b, rows)
            Bounds on ``G U``.
        """
        shift = x0 @ self.Gx.T
        lower, upper = self.lower - shift, self.upper - shift
        if guess is None or self.settings.contact_correction == 0:
            return lower, upper
        lo_shift, hi_shift = self._contact_residual(x0, guess)
        return lower + lo_shift, upper + hi_shift

    def _contact_residual(self, x0: FloatArray, guess: FloatArray) -> tuple[FloatArray, FloatArray]:
        contact = (self.kind <= 1) & (self.stage < self.settings.contact_correction)
        j, k = self.row_state[contact], self.stage[contact]
        X = np.einsum("kij,bj->bki", self.Phi, x0) + np.einsum("kij,bj->bki", self.Gamma, guess)  # (b, N+1, 4)
        xs = X[:, j]  # (b, c, 4)
        us = np.zeros((*xs.shape[:2], 2))
        nu = self.inputs.size
        for col, which in enumerate(self.inputs):
            us[..., which] = guess[:, k * nu + col]
        p = tuple(param_vector(self.params).tolist())
        foot = (self.foot.sole_height, self.foot.mass, self.foot.com_x)
        q1, q2, w1, w2 = (xs[..., i] for i in range(4))
        a1, a2 = accel_terms(q1, q2, w1, w2, us[..., 0], us[..., 1], p)
        fx, fz, cop = foot_wrench_terms(q1, q2, w1, w2, a1, a2, us[..., 0], 0.0, p, foot)
        cop_row, cop_offset, fx_row, fz0 = linear_contact_rows(self.model, self.foot)
        z = np.concatenate([xs, us], axis=-1)
        is_cop = self.kind[contact] == 0
        # true = linear + residual: the linear row's bounds move by -residual; the cone's by mu dFz too
        residual = np.where(is_cop, cop - (z @ cop_row + cop_offset), fx - z @ fx_row)
        widen = np.where(is_cop, 0.0, self.friction_limit * (fz - fz0))
        scale = self.row_scale[contact]
        lo = np.zeros((x0.shape[0], self.kind.size))
        hi = np.zeros((x0.shape[0], self.kind.size))
        lo[:, contact] = (-residual - widen) * scale
        hi[:, contact] = (-residual + widen) * scale
        return lo, hi

    def first_guess(self, x0: FloatArray, solver: MPCSolver) -> FloatArray:
        """A guess (1, N nu) for a trajectory's first step: the QP with the uncorrected rows.

        Parameters
        ----------
        x0 : ndarray, shape (1, 4)
            Start state, rad and rad/s.
        solver : MPCSolver
            The solver of the QP.

        Returns
        -------
        ndarray, shape (1, N nu)
            The guessed input sequence, N·m.
        """
        step = solver.solve_qp(x0[0], self.row_bounds(x0))
        return step.U[None] if np.all(np.isfinite(step.U)) else self.guess(x0, None)

    def guess(self, x0: FloatArray, previous: FloatArray | None) -> FloatArray:
        """Input sequence guess (b, N nu): ``previous`` shifted by one period, else the clipped unconstrained one.

        Parameters
        ----------
        x0 : ndarray, shape (b, 4)
            Start states, rad and rad/s.
        previous : ndarray, shape (b, N nu), or None
            The previous period's input sequences, N·m.

        Returns
        -------
        ndarray, shape (b, N nu)
            Guessed input sequences, N·m.
        """
        if previous is None or not np.all(np.isfinite(previous)):
            return np.clip(x0 @ self.unconstrained.T, -self.u_max, self.u_max)
        nu = self.inputs.size
        return np.concatenate([previous[:, nu:], previous[:, -nu:]], axis=1)


def prediction_matrices(Ad: FloatArray, Bd: FloatArray, N: int) -> tuple[FloatArray, FloatArray]:
    """The condensed prediction of a discrete linear model over ``N`` steps.

    Parameters
    ----------
    Ad : ndarray (n, n)
        State transition over one period.
    Bd : ndarray (n, nu)
        Input matrix over one period (zero-order hold).
    N : int
        Horizon, periods.

    Returns
    -------
    Phi : ndarray (N + 1, n, n)
    Gamma : ndarray (N + 1, n, N nu)
        With ``x_k = Phi_k x0 + Gamma_k U`` for the stacked inputs ``U`` (N nu,).
    """
    n, nu = Bd.shape
    Phi = np.empty((N + 1, n, n))
    Gamma = np.zeros((N + 1, n, N * nu))
    Phi[0] = np.eye(n)
    for k in range(1, N + 1):
        Phi[k] = Ad @ Phi[k - 1]
        Gamma[k] = Ad @ Gamma[k - 1]
        Gamma[k][:, (k - 1) * nu : k * nu] = Bd
    return Phi, Gamma


def build_mpc(
    params: TwoLinkParams,
    settings: MPCSettings | None = None,
    *,
    foot: Foot = NAO_FOOT,
    stance: Stance | None = None,
) -> MPC:
    """Build the condensed QP of the MPC for ``params`` (see the module docstring).

    Parameters
    ----------
    params : TwoLinkParams
        Model constants.
    settings : MPCSettings, optional
        Horizon, weights, limits; default ``MPCSettings()``.
    foot : Foot, keyword-only
        Foot of the CoP and friction rows.
    stance : Stance, optional, keyword-only
        Support interval (default: double support side by side).

    Returns
    -------
    MPC
        The condensed QP and its discrete LQR terminal cost.

    Raises
    ------
    DesignError
        Bad settings or an unstabilisable sampled plant.
    """
    s = settings or MPCSettings()
    model = mpc_model(params, s)
    inputs = np.flatnonzero(np.diag(model.B_N))
    Qm = weight_matrix(np.asarray(s.Q), 4, "Q")
    Ru = np.diag(np.asarray(s.R, dtype=np.float64)[inputs])
    Ku, P, Ad, Bd = dlqr_gain(model.A, model.B_torque[:, inputs], Qm, Ru, period=s.period)
    _, Bd_torque = zoh(model.A, model.B_torque, s.period)
    K = np.zeros((2, 4))
    K[inputs] = Ku
    Phi, Gamma = prediction_matrices(Ad, Bd, s.horizon)
    H, F = _condensed_cost(Qm, Ru, P, Phi, Gamma)
    rows = _constraint_rows(s, model, inputs, Phi, Gamma, foot=foot, stance=stance)
    return MPC(
        settings=s,
        params=params,
        model=model,
        Ad=Ad,
        Bd=Bd,
        Bd_torque=Bd_torque,
        inputs=inputs,
        K=K,
        P=P,
        H=H,
        F=F,
        unconstrained=np.asarray(-np.linalg.solve(H, F), dtype=np.float64),
        G=rows.G,
        Gx=rows.Gx,
        lower=rows.lower,
        upper=rows.upper,
        kind=rows.kind,
        stage=rows.stage,
        row_state=rows.row_state,
        row_scale=rows.scale,
        row_x=rows.row_x,
        row_u=rows.row_u,
        Phi=Phi,
        Gamma=Gamma,
        foot=foot,
        friction_limit=(1.0 - s.friction_margin) * (s.friction_coefficient or 0.0),
        u_max=np.tile(np.asarray(s.torque_limit, dtype=np.float64)[inputs], s.horizon),
        cop_rows=rows.cop_rows,
        cop_x=rows.cop_x,
        cop_offset=rows.cop_offset,
        cop_bounds=rows.cop_bounds,
    )


def _condensed_cost(
    Qm: FloatArray, Ru: FloatArray, P: FloatArray, Phi: FloatArray, Gamma: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``H`` (N nu, N nu) and ``F`` (N nu, 4) of the condensed cost ``U' H U / 2 + (F x0)' U``.

    The cost is ``sum_{k<N} x_k' Q x_k + u_k' R u_k + x_N' P x_N``; ``x_0' Q x_0``
    is constant and left out.
    """
    N = Gamma.shape[0] - 1
    W = np.concatenate([np.broadcast_to(Qm, (N - 1, 4, 4)), P[None]])
    GtW = np.swapaxes(Gamma[1:], 1, 2) @ W  # (N, N nu, 4)
    H = 2.0 * (np.einsum("kij,kjl->il", GtW, Gamma[1:]) + np.kron(np.eye(N), Ru))
    H = 0.5 * (H + H.T)
    F = 2.0 * np.einsum("kij,kjl->il", GtW, Phi[1:])
    return H, F


@dataclass(frozen=True)
class _Rows:
    """The constraint rows of :class:`MPC` (unit norm) and its predicted-CoP rows (see its attributes)."""

    G: FloatArray
    Gx: FloatArray
    lower: FloatArray
    upper: FloatArray
    kind: NDArray[np.intp]
    stage: NDArray[np.intp]
    row_state: NDArray[np.intp]
    scale: FloatArray
    row_x: FloatArray
    row_u: FloatArray
    cop_rows: FloatArray
    cop_x: FloatArray
    cop_offset: float
    cop_bounds: tuple[float, float]


# One constraint row before scaling: (G, Gx, lower, upper, kind, stage k, predicted state j, its form of x_j and
# of u_k).
_Row = tuple[FloatArray, FloatArray, float, float, int, int, int, FloatArray, FloatArray]


def _constraint_rows(
    s: MPCSettings,
    model: LinearModel,
    inputs: NDArray[np.intp],
    Phi: FloatArray,
    Gamma: FloatArray,
    *,
    foot: Foot,
    stance: Stance | None,
) -> _Rows:
    """Every row on ``U``: contact rows per input period, state rows per predicted state, scaled to unit norm."""
    N, nu = s.horizon, inputs.size
    # The inputs of step k in U, as a (nu, N nu) selector.
    E = np.zeros((N, 2, N * nu))
    for k in range(N):
        E[k][inputs, k * nu : (k + 1) * nu] = np.eye(nu)
    cop_row, cop_offset, fx_row, fz0 = linear_contact_rows(model, foot)
    back, front = (stance or Stance()).support_interval(foot)
    shrink = s.cop_margin * (front - back)
    cop_lo, cop_hi = back + shrink - cop_offset, front - shrink - cop_offset
    rows: list[_Row] = []
    cop_G = np.empty((N, N * nu))
    cop_X = np.empty((N, 4))
    for k in range(N):
        # The torque is held over the period: the contact rows at both of its ends.
        for row, lo, hi, kind in _stage_rows(s, cop_row, fx_row, fz0, cop_lo, cop_hi, k):
            for end in (k, k + 1):
                G = row[:4] @ Gamma[end] + row[4:] @ E[k]
                rows.append((G, row[:4] @ Phi[end], lo, hi, kind, k, end, row[:4], row[4:][inputs]))
        cop_G[k] = cop_row[:4] @ Gamma[k] + cop_row[4:] @ E[k]
        cop_X[k] = cop_row[:4] @ Phi[k]
    for k in range(1, N + 1):
        for row, lo, hi, kind in _state_rows(s, k):
            rows.append((row @ Gamma[k], row @ Phi[k], lo, hi, kind, k, k, row, np.zeros(nu)))
    return _unit_rows(rows, N * nu, cop_G, cop_X, cop_offset, (back + shrink, front - shrink))


def _unit_rows(
    rows: list[_Row],
    width: int,
    cop_G: FloatArray,
    cop_X: FloatArray,
    cop_offset: float,
    cop_bounds: tuple[float, float],
) -> _Rows:
    """The rows as arrays, each scaled to unit norm; rows that ``U`` cannot change are dropped."""
    G = np.array([r[0] for r in rows]).reshape(len(rows), width)
    Gx = np.array([r[1] for r in rows]).reshape(len(rows), 4)
    lower = np.array([r[2] for r in rows])
    upper = np.array([r[3] for r in rows])
    norm = np.linalg.norm(G, axis=1)
    keep = norm > 1e-12 * max(norm.max(initial=0.0), 1.0)
    scale = 1.0 / norm[keep]
    return _Rows(
        G=G[keep] * scale[:, None],
        Gx=Gx[keep] * scale[:, None],
        lower=lower[keep] * scale,
        upper=upper[keep] * scale,
        kind=np.array([r[4] for r in rows], dtype=np.intp)[keep],
        stage=np.array([r[5] for r in rows], dtype=np.intp)[keep],
        row_state=np.array([r[6] for r in rows], dtype=np.intp)[keep],
        scale=scale,
        row_x=np.array([r[7] for r in rows]).reshape(len(rows), 4)[keep],
        row_u=np.array([r[8] for r in rows]).reshape(len(rows), -1)[keep],
        cop_rows=cop_G,
        cop_x=cop_X,
        cop_offset=cop_offset,
        cop_bounds=cop_bounds,
    )


def _stage_rows(
    s: MPCSettings, cop_row: FloatArray, fx_row: FloatArray, fz0: float, cop_lo: float, cop_hi: float, k: int
) -> list[tuple[FloatArray, float, float, int]]:
    """Rows on (x_k, u_k): the CoP inside the tightened support, the friction cone."""
    out = [(cop_row, cop_lo, cop_hi, 0)]
    if s.friction_coefficient is not None:
        limit = (1.0 - s.friction_margin) * s.friction_coefficient * fz0
        out.append((fx_row, -limit, limit, 1))
    return out


def _state_rows(s: MPCSettings, k: int) -> list[tuple[FloatArray, float, float, int]]:
    """Rows on x_k (k >= 1): velocity limits, joint range, tightened by their margins."""
    out: list[tuple[FloatArray, float, float, int]] = []
    eye = np.eye(4)
    if s.velocity_limit is not None:
        for i, v in enumerate(s.velocity_limit):
            limit = (1.0 - s.velocity_margin) * v
            out.append((eye[2 + i], -limit, limit, 2))
    if s.joint_range is not None:
        for i, (lo, hi) in enumerate(s.joint_range):
            out.append((eye[i], (1.0 - s.joint_margin) * lo, (1.0 - s.joint_margin) * hi, 3))
    return out
