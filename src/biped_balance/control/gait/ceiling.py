"""The physical ceiling of push recovery while walking: the largest push any stepping strategy captures on the LIP.

N-step capturability (Koolen, de Boer, Rebula, Goswami, Pratt, "Capturability-based analysis and
control of legged locomotion, Part 1", IJRR 31(9), 2012) of the linear inverted pendulum with a
finite foot, taken one axis at a time (the soles and the step bounds are boxes in the stance foot's
frame, so the sagittal and lateral DCM dynamics decouple), for a push that arrives *during* a step's
single support.

Along the push's unit direction the DCM ``xi`` (offset from the stance ankle, m) obeys
``d xi / dt = omega (xi - p) + a / omega`` with the CoP ``p`` within ``[-, r]`` of the stance ankle
(``r``: the sole's reach towards the push: the toe, the heel or the half-width) and ``a = Δv / Δt``
while a push of duration ``Δt`` acts.  The push's part of the DCM, ``dxi' = omega dxi + a / omega``,
does not depend on the CoP or the steps, so for every strategy the state after the push equals that
of an instantaneous DCM jump at the push onset of

``J = Δv (1 - e^{-omega Δt}) / (omega^2 Δt)``  (``Δv / omega`` for a short push),

and the ceiling is the largest ``Δv`` whose jump keeps the DCM within the N-step capture distance
``d_N`` at the onset.  The best strategy is bang-bang: the CoP on the sole's edge towards the push,
every step as long as the bounds allow towards the push and as early as they allow (while the DCM is
beyond the CoP's reach it diverges, so waiting only loses).  The current step lands ``max(T_min,
elapsed) - elapsed`` after the onset (its single support at least ``T_min``), every later one
``T_min`` after the one before (double support counted in it: on the LIP the CoP jumps to the new
foot at touchdown).  Steps alternate between two advances along the push: ``l_1`` (the current
step, and every odd one) and ``l_2``: forward ``(l, l)``; sideways towards the swing foot ``(w_max,
-w_min)`` (the next swing foot is on the far side and must land at least ``w_min`` from the stance
ankle), towards the stance foot ``(-w_min, w_max)``.  With ``e = e^{-omega T_min}``, the capture
distance of a foot just landed by an odd (``E_1``) or even (``E_2``) step, ``m`` steps or fewer
still to come:

``E_1(0) = max(r, r - l_1)``, ``E_2(0) = max(r, r - l_2)`` (standing on both feet: the previous foot's
edge when it lies further along the push),

``E_1(m) = max(E_1(0), r + (E_2(m - 1) + l_2 - r) e)``, ``E_2(m) = max(E_2(0), r + (E_1(m - 1) + l_1 - r) e)``,

and at the push onset, N steps or fewer with the current one (N >= 1):
``d_N = r + (E_1(N - 1) + l_1 - r) e^{-omega w}``, ``w`` the wait to the current touchdown.  For
equal advances this is Koolen's ``s_N`` (:func:`biped_balance.model.lip.n_step_distance` with
``stepping``).  The ceiling is ``Δv_N = max(0, d_N - xi_0) / (J / Δv)``, ``xi_0`` the unpushed
DCM's offset at the onset.

It is a ceiling, not a prediction: the CoP may sit on the sole's very edge at any ankle torque, the
swing foot may land anywhere within the bounds at once, the CoM height is constant and the push's
angular momentum is ignored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from biped_balance.model.params import ParameterError

__all__ = ["PushCeiling", "push_ceiling", "push_kick"]

UNLIMITED_TOLERANCE = 1e-13
"""With ``steps=None`` the recursion stops once ``E_1`` and ``E_2`` change by less than this in one step, m."""


def _number(name: str, value: object, *, low: float = -math.inf, positive: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or float(value) < low or (positive and not float(value) > 0):  # type: ignore[arg-type]
        bound = "> 0" if positive else (f">= {low:g}" if low > -math.inf else "finite")
        raise ParameterError(f"{name} must be a finite number {bound} (got {value!r})")
    return float(value)  # type: ignore[arg-type]


def push_kick(duration: float, *, omega: float) -> float:
    """The DCM jump at the push onset equivalent to a push of ``Δv = 1`` m/s lasting ``duration``, s (see module).

    Parameters
    ----------
    duration : float
        The push's duration ``Δt``, s (>= 0; 0: an impulse).
    omega : float, keyword-only
        ``sqrt(g / z)``, 1/s (> 0).

    Returns
    -------
    float
        ``(1 - e^{-omega Δt}) / (omega^2 Δt)``, m per m/s (``1 / omega`` for ``Δt = 0``).
    """
    dt = _number("duration", duration, low=0.0)
    w = _number("omega", omega, positive=True)
    x = w * dt
    if x < 1e-8:
        return (1.0 - x / 2.0) / w
    return -math.expm1(-x) / (w * x)


@dataclass(frozen=True)
class PushCeiling:
    """The largest push one direction's N-step capturability allows (:func:`push_ceiling`).

    Attributes
    ----------
    dv : float
        The ceiling ``Δv_N``, m/s (>= 0).
    capture_distance : float
        ``d_N``: the largest DCM offset from the stance ankle along the push, at the onset, from
        which N steps or fewer capture, m.
    dcm : float
        The unpushed DCM's offset ``xi_0`` at the onset, m.
    kick : float
        The DCM jump per m/s of the push, m/(m/s) (:func:`push_kick`).
    wait : float
        From the onset to the current step's earliest touchdown, s.
    steps : int
        The N it was computed for (for ``steps=None``, the count at which it converged).
    """

    dv: float
    capture_distance: float
    dcm: float
    kick: float
    wait: float
    steps: int

    def __post_init__(self) -> None:
        for name in ("dv", "capture_distance", "dcm", "kick", "wait"):
            _number(name, getattr(self, name))
        if self.dv < 0 or self.kick <= 0 or self.wait < 0:
            raise ParameterError("dv and wait must be >= 0, kick > 0")
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 1:
            raise ParameterError(f"steps must be an integer >= 1 (got {self.steps!r})")


def push_ceiling(
    *,
    dcm: float,
    elapsed: float,
    duration: float,
    omega: float,
    reach: float,
    advances: tuple[float, float],
    min_step_time: float,
    steps: int | None = None,
) -> PushCeiling:
    """The largest Δv along one direction that any stepping strategy captures in ``steps`` steps (module docstring).

    Parameters
    ----------
    dcm : float, keyword-only
        The unpushed DCM's offset from the stance ankle along the push at its onset, m.
    elapsed : float, keyword-only
        Time into the single support at the onset, s (>= 0).
    duration : float, keyword-only
        The push's duration, s (>= 0).
    omega : float, keyword-only
        ``sqrt(g / z)``, 1/s (> 0).
    reach : float, keyword-only
        The sole's CoP reach from the ankle towards the push, m (>= 0; 0: a point foot).
    advances : (float, float), keyword-only
        The largest advance along the push of the odd steps (the current one first) and of the even
        ones, m, from the stance ankle to the landing (negative: the step must land behind).
    min_step_time : float, keyword-only
        ``T_min``: the shortest single support of the current step, and step-to-step time after it, s (> 0).
    steps : int or None, keyword-only
        N >= 1, the current step counted; None: unlimited (iterated to :data:`UNLIMITED_TOLERANCE`).

    Returns
    -------
    PushCeiling

    Raises
    ------
    ParameterError
        For an input out of its range.
    """
    xi0 = _number("dcm", dcm)
    t = _number("elapsed", elapsed, low=0.0)
    w = _number("omega", omega, positive=True)
    r = _number("reach", reach, low=0.0)
    t_min = _number("min_step_time", min_step_time, positive=True)
    if len(advances) != 2:
        raise ParameterError(f"advances must be two numbers, m (got {advances!r})")
    l1, l2 = (_number("advances", a) for a in advances)
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= 100_000):
        raise ParameterError(f"steps must be an integer within [1, 100000] or None (got {steps!r})")
    kick = push_kick(duration, omega=w)
    e = math.exp(-w * t_min)
    wait = max(t_min, t) - t
    first = math.exp(-w * wait)
    e1_0, e2_0 = max(r, r - l1), max(r, r - l2)
    e1, e2 = e1_0, e2_0  # E_1(m), E_2(m), m = 0
    n = 1
    d = r + (e1 + l1 - r) * first
    limit = 100_000 if steps is None else steps
    while n < limit:
        e1_next, e2_next = max(e1_0, r + (e2 + l2 - r) * e), max(e2_0, r + (e1 + l1 - r) * e)
        change = max(e1_next - e1, e2_next - e2)  # E_1, E_2 never shrink with m
        e1, e2 = e1_next, e2_next
        n += 1
        d = r + (e1 + l1 - r) * first
        if steps is None and change < UNLIMITED_TOLERANCE:
            break
    return PushCeiling(
        dv=max(0.0, d - xi0) / kick,
        capture_distance=d,
        dcm=xi0,
        kick=kick,
        wait=wait,
        steps=n,
    )
