"""Model parameters of the sagittal two-link inverted pendulum.

Link 1 is both legs together, pivoting at the ankle; link 2 is the trunk, head
and arms, pivoting at the hip.  All quantities are SI.  Parameters are frozen
and validated on construction; make variants with :func:`dataclasses.replace`
or the helpers :func:`golden_section` and :func:`add_boots`.

Friction defaults
-----------------
The paper gives no friction values and neither does Aldebaran's data.  The
defaults ``c = 0.05 N·m`` (Coulomb) and ``v = 0.05 N·m·s/rad`` (viscous) per
joint are a stated assumption, sized against NAO's pitch actuators: the
Coulomb part is about 1.7 % of a pitch joint's 3.023 N·m continuous limit
(:data:`biped_balance.model.nao.JOINT_TORQUE`; geared DC joints typically lose
a few per cent of rated torque to gear friction), and the viscous part costs
0.32 N·m, about 10 % of that limit, at the 6.4 rad/s velocity limit
(:data:`biped_balance.model.nao.JOINT_VELOCITY`).  Change them with ``dataclasses.replace`` or ``--param``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

__all__ = [
    "ACTUATOR_RANGES",
    "GOLDEN_RATIO",
    "PRESETS",
    "RANGES",
    "SCALED_FIELDS",
    "ParameterError",
    "TwoLinkParams",
    "add_boots",
    "golden_section",
    "model_error_draws",
    "perturbed_params",
    "preset",
    "reflected_inertia",
]

GOLDEN_RATIO = (1.0 + math.sqrt(5.0)) / 2.0
"""φ = 1.6180339887…; the paper rounds it to 1.618."""


class ParameterError(ValueError):
    """A model parameter is outside its allowed range."""


_DEFAULT_COULOMB = 0.05  # N·m, see module docstring
_DEFAULT_VISCOUS = 0.05  # N·m·s/rad, see module docstring

RANGES: dict[str, tuple[float, float, str, str]] = {
    "m1": (1e-3, 1e4, "kg", "leg mass"),
    "m2": (1e-3, 1e4, "kg", "trunk mass"),
    "l1": (1e-3, 100.0, "m", "leg length"),
    "l2": (1e-3, 100.0, "m", "trunk length"),
    "J1": (0.0, 1e7, "kg·m²", "leg inertia about its CoM"),
    "J2": (0.0, 1e7, "kg·m²", "trunk inertia about its CoM"),
    "c1": (0.0, 1e6, "N·m", "ankle Coulomb friction"),
    "c2": (0.0, 1e6, "N·m", "hip Coulomb friction"),
    "v1": (0.0, 1e6, "N·m·s/rad", "ankle viscous friction"),
    "v2": (0.0, 1e6, "N·m·s/rad", "hip viscous friction"),
    "alpha": (0.0, 1e6, "s/rad", "tanh sharpness"),
    "g": (0.0, 100.0, "m/s²", "gravity"),
    "Ja1": (0.0, 1e7, "kg·m²", "ankle armature"),
    "Ja2": (0.0, 1e7, "kg·m²", "hip armature"),
}
"""Allowed range (low, high, unit, meaning) of each :class:`TwoLinkParams` field.

Physical, and wide: a gram to ten tonnes per link, a millimetre to 100 m of
link, up to 1e7 kg·m² of inertia (a ten-tonne 100 m rod has m l²/12 = 8e6),
gravity from none (a free plant) to 100 m/s² (Jupiter's is 25).  The
bounds keep every product the model forms (``m l²``, ``det M``) finite in
floating point, so a value like 1e308 is refused here, named, rather than
overflowing later.  ``alpha`` must also be > 0; ``lc1`` and ``lc2`` are
within their links, ``0 <= lc1 <= l1`` and ``0 <= lc2 <= l2``.
"""
_POSITIVE = ("alpha",)

ACTUATOR_RANGES: dict[str, tuple[float, float, str]] = {
    "torque": (1e-3, 1e5, "N·m"),
    "velocity": (1e-2, 1e3, "rad/s"),
}
"""Allowed (low, high, unit) of a joint's torque and velocity limit: from a micro-servo's milli-newton-metre
to 1e5 N·m (the H1's hips sum to 400), and from 0.01 rad/s to 1000 rad/s (10 000 rpm at the joint).
Outside them a limit is a wrong input (1e308, 1e-300), not a robot."""


@dataclass(frozen=True)
class TwoLinkParams:
    """Physical constants of the two-link inverted pendulum.

    Each field must be finite and within its range of :data:`RANGES`
    (:class:`ParameterError` names the field, its unit and the range).

    Attributes
    ----------
    m1 : float
        Mass of link 1 (legs), kg (> 0).
    m2 : float
        Mass of link 2 (trunk, head, arms), kg (> 0).
    l1 : float
        Length of link 1, ankle to hip, m (> 0).
    l2 : float
        Length of link 2, hip to top, m (> 0; enters only the geometry, not
        the dynamics).
    lc1 : float
        Distance of link 1's centre of mass from the ankle, m; 0 <= lc1 <= l1
        (``lc1 = l1``: the mass sits at the hip).
    lc2 : float
        Distance of link 2's centre of mass from the hip, m; 0 <= lc2 <= l2.
    J1 : float
        Pitch moment of inertia of link 1 about its own centre of mass,
        kg·m² (>= 0; 0 is a point mass).
    J2 : float
        Pitch moment of inertia of link 2 about its own centre of mass,
        kg·m² (>= 0).
    c1, c2 : float
        Coulomb friction at the ankle and the hip, N·m (>= 0).
    v1, v2 : float
        Viscous friction at the ankle and the hip, N·m·s/rad (>= 0).
    alpha : float
        Sharpness of the tanh approximation of sgn, s/rad (> 0); the paper's
        value is 50.
    g : float
        Gravitational acceleration, m/s² (>= 0).
    Ja1, Ja2 : float
        Armature: the rotor inertia of the ankle and the hip actuator as seen
        at the joint, kg·m² (>= 0; default 0).  It is the *reflected* inertia,
        ``N² I_rotor`` for a rotor of inertia ``I_rotor`` behind a gear of
        ratio ``N`` (:func:`reflected_inertia`), and adds to the diagonal
        entry of the mass matrix of the joint it drives (``M11 += Ja1``,
        ``M22 += Ja2``), as MuJoCo's joint ``armature`` does.  The coupling of
        a rotor spinning on a moving link (order ``N I_rotor``, ``1/N`` of
        the reflected term) is neglected, and the rotor's reaction stays in
        the joint (the ground sees the links' momentum only).

    Notes
    -----
    The mass matrix must be positive definite at every ``q``; its smallest
    determinant is at ``q2 = pi``::

        det M(pi) = a c + m2 l1² J2 + Ja2 (a + J2 + m2 (l1 - lc2)²),
        a = J1 + m1 lc1² + Ja1,   c = J2 + m2 lc2²,

    a sum of terms >= 0.  Construction refuses parameters that make it
    (nearly) zero: link 2 without inertia about the hip (``J2 = lc2 = Ja2 =
    0``), or a point-mass link 2 on a link 1 without inertia about the ankle
    (``J2 = 0`` and ``J1 = lc1 = Ja1 = 0``).
    """

    m1: float
    m2: float
    l1: float
    l2: float
    lc1: float
    lc2: float
    J1: float
    J2: float
    c1: float = _DEFAULT_COULOMB
    c2: float = _DEFAULT_COULOMB
    v1: float = _DEFAULT_VISCOUS
    v2: float = _DEFAULT_VISCOUS
    alpha: float = 50.0
    g: float = 9.81
    Ja1: float = 0.0
    Ja2: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"{f.name} must be a real number (got {value!r})")
            if not math.isfinite(value):
                raise ParameterError(f"{f.name} must be finite (got {value})")
            # Store plain floats so that hashing, JSON and numba see one type.
            object.__setattr__(self, f.name, float(value))
        for name, (low, high, unit, what) in RANGES.items():
            value = getattr(self, name)
            if not low <= value <= high or (value == 0.0 and name in _POSITIVE):
                span = f"({low:g}, {high:g}]" if low == 0.0 and name in _POSITIVE else f"[{low:g}, {high:g}]"
                raise ParameterError(f"{name} ({what}) must be within {span} {unit} (got {value:g})")
        for lc, length in (("lc1", "l1"), ("lc2", "l2")):
            if not 0.0 <= getattr(self, lc) <= getattr(self, length):
                raise ParameterError(
                    f"{lc} must satisfy 0 <= {lc} <= {length} = {getattr(self, length)} (got {getattr(self, lc)})"
                )
        self._check_mass_matrix()

    def _check_mass_matrix(self) -> None:
        # det M(q2) is smallest at q2 = pi, where it is a sum of terms >= 0 (class Notes).
        m1, m2, l1, lc1, lc2, J1, J2 = self.m1, self.m2, self.l1, self.lc1, self.lc2, self.J1, self.J2
        a = J1 + m1 * lc1 * lc1 + self.Ja1
        c = J2 + m2 * lc2 * lc2
        det = a * c + m2 * l1 * l1 * J2 + self.Ja2 * (a + J2 + m2 * (l1 - lc2) ** 2)
        m22 = c + self.Ja2
        scale = (a + J2 + m2 * (l1 + lc2) ** 2) * m22  # M11 M22 at most: a det below 1e-12 of it is singular
        if m22 <= 0.0:
            raise ParameterError(
                "the mass matrix is singular: link 2 has no inertia about the hip (J2 = lc2 = Ja2 = 0); "
                "give J2, lc2 or Ja2 > 0"
            )
        if det <= 1e-12 * scale:
            raise ParameterError(
                f"the mass matrix is singular at q2 = pi (det M = {det:.3g} kg²·m⁴): link 2 is a point mass "
                "(J2 = 0) and link 1 has (almost) no inertia about the ankle of its own "
                f"(J1 + m1 lc1² + Ja1 = {a:.3g} kg·m²); give J1, lc1, Ja1 or J2 > 0"
            )

    @classmethod
    def from_joint_inertias(
        cls,
        *,
        m1: float,
        m2: float,
        l1: float,
        l2: float,
        lc1: float,
        lc2: float,
        I1: float,
        I2: float,
        Ja1: float = 0.0,
        Ja2: float = 0.0,
        c1: float = _DEFAULT_COULOMB,
        c2: float = _DEFAULT_COULOMB,
        v1: float = _DEFAULT_VISCOUS,
        v2: float = _DEFAULT_VISCOUS,
        alpha: float = 50.0,
        g: float = 9.81,
    ) -> TwoLinkParams:
        """Parameters from the links' inertias about their joint axes (as identified models give them).

        ``I1`` is link 1's pitch inertia about the ankle axis, ``I2`` link 2's
        about the hip axis, kg·m²; by the parallel-axis theorem
        ``J1 = I1 - m1 lc1²`` and ``J2 = I2 - m2 lc2²``.  An inertia below
        its point-mass part ``m lc²`` is refused (a shortfall within 1e-12
        relative is rounding and gives ``J = 0``).  ``I1`` and ``I2`` exclude
        the armature ``Ja1``, ``Ja2``.  The other arguments are the fields of
        :class:`TwoLinkParams`.

        Parameters
        ----------
        m1, m2 : float, keyword-only
            Link masses, kg.
        l1, l2 : float, keyword-only
            Link lengths, m.
        lc1, lc2 : float, keyword-only
            CoM distances from the ankle and the hip, m.
        I1, I2 : float, keyword-only
            Pitch inertias about the ankle and the hip axis, kg·m².
        Ja1, Ja2 : float, keyword-only
            Armature at the ankle and the hip, kg·m².
        c1, c2 : float, keyword-only
            Coulomb friction, N·m.
        v1, v2 : float, keyword-only
            Viscous friction, N·m·s/rad.
        alpha : float, keyword-only
            Sharpness of the tanh approximation of sgn, s/rad.
        g : float, keyword-only
            Gravitational acceleration, m/s².

        Returns
        -------
        TwoLinkParams
            The same model with ``J1``, ``J2`` about the centres of mass.
        """
        J = []
        for k, inertia, m, lc in (("1", I1, m1, lc1), ("2", I2, m2, lc2)):
            for label, value in (("I" + k, inertia), ("m" + k, m), ("lc" + k, lc)):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise ParameterError(f"{label} must be a finite real number (got {value!r})")
            point = m * lc * lc
            shortfall = point - inertia
            if shortfall > 1e-12 * point and m > 0:  # a bad mass is left to the field checks
                raise ParameterError(
                    f"I{k} must be >= m{k} lc{k}² = {point:.6g} kg·m², the point-mass part of an inertia about "
                    f"the joint (got {inertia})"
                )
            J.append(0.0 if 0 < shortfall <= 1e-12 * point else inertia - point)
        return cls(
            m1=m1, m2=m2, l1=l1, l2=l2, lc1=lc1, lc2=lc2, J1=J[0], J2=J[1],
            c1=c1, c2=c2, v1=v1, v2=v2, alpha=alpha, g=g, Ja1=Ja1, Ja2=Ja2,
        )  # fmt: skip

    @property
    def joint_inertias(self) -> tuple[float, float]:
        """Pitch inertias of link 1 about the ankle and link 2 about the hip, kg·m² (no armature).

        ``(J1 + m1 lc1², J2 + m2 lc2²)``: the inverse of :meth:`from_joint_inertias`.
        """
        return (self.J1 + self.m1 * self.lc1 * self.lc1, self.J2 + self.m2 * self.lc2 * self.lc2)

    def as_dict(self) -> dict[str, float]:
        """All 16 fields by name, in declaration order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the 16 fields, in declaration order."""
        return tuple(f.name for f in fields(cls))

    @property
    def total_mass(self) -> float:
        """m1 + m2, kg."""
        return self.m1 + self.m2

    @property
    def com_height(self) -> float:
        """Height of the links' CoM above the ankle, upright, m."""
        return (self.m1 * self.lc1 + self.m2 * (self.l1 + self.lc2)) / (self.m1 + self.m2)


def reflected_inertia(rotor_inertia: float, gear_ratio: float) -> float:
    """Armature of a geared joint, ``gear_ratio² x rotor_inertia``, kg·m² (for ``Ja1``, ``Ja2``).

    Parameters
    ----------
    rotor_inertia : float
        Inertia of the motor rotor (and the gear stages turning with it) about
        its own axis, kg·m² (>= 0).
    gear_ratio : float
        Rotor turns per joint turn (> 0; e.g. NAO's leg pitch joints: 130.85).

    Returns
    -------
    float
        The reflected inertia at the joint, kg·m².
    """
    if not (math.isfinite(rotor_inertia) and rotor_inertia >= 0.0):
        raise ParameterError(f"rotor_inertia must be finite and >= 0 kg·m² (got {rotor_inertia})")
    if not (math.isfinite(gear_ratio) and gear_ratio > 0.0):
        raise ParameterError(f"gear_ratio must be finite and > 0 (got {gear_ratio})")
    return rotor_inertia * gear_ratio * gear_ratio


def _nao() -> TwoLinkParams:
    # Two-link sagittal equivalent of NAO V5 from ../shared/nao-data.md,
    # derived there from the V5 URDF [U]: knees locked, both legs as one link,
    # arms hanging; feet excluded (they stay on the ground).
    return TwoLinkParams(m1=1.3822, m2=3.3112, l1=0.2029, l2=0.33, lc1=0.1075, lc2=0.1254, J1=4.82e-3, J2=3.18e-2)


def _paper(lc: float) -> TwoLinkParams:
    # The paper gives lengths and mass centres only; masses are NAO's and each
    # link is taken as a uniform rod about its own CoM, J = m l² / 12.
    nao = _nao()
    length = 0.27
    return TwoLinkParams(
        m1=nao.m1,
        m2=nao.m2,
        l1=length,
        l2=length,
        lc1=lc,
        lc2=lc,
        J1=nao.m1 * length**2 / 12.0,
        J2=nao.m2 * length**2 / 12.0,
    )


PRESETS: dict[str, TwoLinkParams] = {
    "nao": _nao(),
    "paper-mid": _paper(0.135),
    # The paper's golden section uses φ rounded to 1.618: lc = 0.27 / 2.618.
    "paper-golden": _paper(0.27 / (1.0 + 1.618)),
}
"""Named parameter sets: ``nao``, ``paper-mid``, ``paper-golden``."""


def preset(name: str) -> TwoLinkParams:
    """Return the named preset; raise :class:`ParameterError` for an unknown name.

    Parameters
    ----------
    name : str
        One of :data:`PRESETS`' keys: ``"nao"``, ``"paper-mid"``, ``"paper-golden"``.

    Returns
    -------
    TwoLinkParams
        The preset's (frozen) parameters.

    Raises
    ------
    ParameterError
        For an unknown name.

    Examples
    --------
    >>> nao = preset("nao")
    >>> print(f"{nao.total_mass:.4f} kg, CoM {nao.com_height:.4f} m above the ankle")
    4.6934 kg, CoM 0.2633 m above the ankle
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError(f"unknown preset {name!r}; choose one of {', '.join(sorted(PRESETS))}") from None


def golden_section(params: TwoLinkParams, *, phi: float = GOLDEN_RATIO) -> TwoLinkParams:
    """Move both mass centres to the golden section of their links.

    Each ``lc_i`` is placed so that ``(l_i - lc_i) / lc_i = phi``, i.e.
    ``lc_i = l_i / (1 + phi)``.  Masses and the inertias about the centres of
    mass are kept (the paper redistributes the mass without saying how the
    inertia changes).

    Parameters
    ----------
    params : TwoLinkParams
        The model to modify.
    phi : float, keyword-only
        The ratio; default the exact golden ratio (the paper uses 1.618).

    Returns
    -------
    TwoLinkParams
        ``params`` with ``lc1``, ``lc2`` moved.
    """
    if not (math.isfinite(phi) and phi > 0.0):
        raise ParameterError(f"phi must be finite and > 0 (got {phi})")
    return replace(params, lc1=params.l1 / (1.0 + phi), lc2=params.l2 / (1.0 + phi))


def add_boots(params: TwoLinkParams, mass: float, height: float) -> TwoLinkParams:
    """Add a point mass ("boots") to link 1 at ``height`` above the ankle.

    The combined link keeps the ankle as its pivot: the new mass is
    ``m1 + mass``, the new centre of mass the mass-weighted mean, and the new
    inertia about it follows from the parallel-axis theorem.

    Parameters
    ----------
    params : TwoLinkParams
        The model to modify.
    mass : float
        Added mass, kg (>= 0).
    height : float
        Height of the added mass above the ankle axis along link 1, m;
        0 <= height <= l1 (between the ankle and the knee on a real leg).

    Returns
    -------
    TwoLinkParams
        ``params`` with link 1's ``m1``, ``lc1``, ``J1`` combined.
    """
    if not (math.isfinite(mass) and mass >= 0.0):
        raise ParameterError(f"boot mass must be finite and >= 0 kg (got {mass})")
    if not (math.isfinite(height) and 0.0 <= height <= params.l1):
        raise ParameterError(f"boot height must satisfy 0 <= height <= l1 = {params.l1} m (got {height})")
    m1 = params.m1 + mass
    lc1 = (params.m1 * params.lc1 + mass * height) / m1
    J1 = params.J1 + params.m1 * (params.lc1 - lc1) ** 2 + mass * (height - lc1) ** 2
    return replace(params, m1=m1, lc1=lc1, J1=J1)


SCALED_FIELDS: tuple[str, ...] = ("m1", "m2", "l1", "l2", "lc1", "lc2", "J1", "J2", "c1", "c2", "v1", "v2")
"""The parameters a model error scales (not alpha, the tanh sharpness, nor g, nor the armature
Ja1, Ja2: a rotor is a catalogue part, and the 12 draws per model stay as they were)."""


def perturbed_params(robot: TwoLinkParams, level: float, draw: Sequence[float]) -> TwoLinkParams:
    """``robot`` with each of :data:`SCALED_FIELDS` scaled by ``1 + level * draw``.

    Parameters
    ----------
    robot : TwoLinkParams
        The nominal model.
    level : float
        ±fraction, 0 <= level < 1; 0 returns ``robot`` unchanged.
    draw : sequence of 12 floats
        Values in [-1, 1], one per scaled field.

    Returns
    -------
    TwoLinkParams
        The perturbed model (``lc_i`` capped at 0.95 ``l_i``).
    """
    if not (math.isfinite(level) and 0.0 <= level < 1.0):
        raise ParameterError(f"model error level must satisfy 0 <= level < 1 (got {level})")
    if level == 0:
        return robot
    values = {
        name: getattr(robot, name) * (1.0 + level * float(u)) for name, u in zip(SCALED_FIELDS, draw, strict=True)
    }
    # A CoM must stay inside its link; the bound binds only at large levels.
    values["lc1"] = min(values["lc1"], 0.95 * values["l1"])
    values["lc2"] = min(values["lc2"], 0.95 * values["l2"])
    return replace(robot, **values)


def model_error_draws(n: int, seed: int, *, stream: int = 1) -> list[list[float]]:
    """``n`` seeded draws in [-1, 1]^12 for :func:`perturbed_params`.

    ``stream`` separates users of the same seed: the robustness benchmark
    draws from stream 1, sweeps and tuning from stream 2, so that a design
    tuned on its draws is scored on others.

    Parameters
    ----------
    n : int
        Number of draws.
    seed : int
        Seed of the generator.
    stream : int, keyword-only
        Which stream of ``seed`` (1: robustness benchmark, 2: sweeps and tuning).

    Returns
    -------
    list of list of float
        ``n`` lists of 12 values in [-1, 1], one per :data:`SCALED_FIELDS` entry.
    """
    import numpy as np

    rng = np.random.default_rng([seed, stream])
    draws: list[list[float]] = rng.uniform(-1.0, 1.0, size=(n, len(SCALED_FIELDS))).tolist()
    return draws
