"""A library of real humanoids: two-link equivalents imported from openly licensed models.

Each preset is a robot file (TOML, :mod:`biped_balance.io.robot_file`) in this
package, written by :func:`biped_balance.robots.build.build` with the importer
from the named source: repository, file, commit and licence are in each
file's ``[source]`` table.  Only numbers are shipped, never meshes; one model,
the Berkeley Humanoid, also ships as a kinematic and inertial copy of its MJCF
(``sources/``, BSD-3-Clause) so that a test re-derives its preset and the
multi-body check can run on it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from biped_balance.io.robot_file import RobotFile, read_robot
from biped_balance.model.params import ParameterError

__all__ = ["ROBOT_NAMES", "STUDY_NAMES", "robot_preset", "robot_source"]

ROBOT_NAMES: tuple[str, ...] = (
    "robotis-op3",
    "nao-v5",
    "nao-v5-armature",
    "nao-v6",
    "berkeley-humanoid",
    "booster-t1",
    "unitree-g1",
    "unitree-h1",
)
"""The robot presets, smallest first."""

STUDY_NAMES: tuple[str, ...] = (
    "robotis-op3",
    "nao-v5",
    "berkeley-humanoid",
    "booster-t1",
    "unitree-g1",
    "unitree-h1",
)
"""One robot per body plan (the NAO variants share nao-v5's two-link equivalent; they differ in the DCM
period and the armature, which the multi-body check sees)."""

_SOURCES = {"berkeley-humanoid": "berkeley_humanoid.xml"}


def _path(name: str) -> Path:
    return Path(str(resources.files(__package__).joinpath(f"{name}.toml")))


def robot_preset(name: str) -> RobotFile:
    """The named robot; :class:`ParameterError` for an unknown name.

    Parameters
    ----------
    name : str
        One of :data:`ROBOT_NAMES`.

    Returns
    -------
    RobotFile
        The shipped robot file, read and validated.

    Raises
    ------
    ParameterError
        For an unknown name.

    Examples
    --------
    >>> robot = robot_preset("unitree-h1")
    >>> robot.name, f"{robot.params.total_mass:.2f} kg"
    ('unitree-h1', '50.54 kg')
    """
    if name not in ROBOT_NAMES:
        raise ParameterError(f"unknown robot {name!r}; choose one of {', '.join(ROBOT_NAMES)}")
    return read_robot(_path(name))


def robot_source(name: str) -> Path | None:
    """The shipped model file of robot ``name`` (None: numbers only; NAO's comes from :func:`nao_mjcf`).

    Parameters
    ----------
    name : str
        One of :data:`ROBOT_NAMES`.

    Returns
    -------
    Path or None
        The shipped source file, or None.

    Raises
    ------
    ParameterError
        For an unknown name.
    """
    if name not in ROBOT_NAMES:
        raise ParameterError(f"unknown robot {name!r}; choose one of {', '.join(ROBOT_NAMES)}")
    file = _SOURCES.get(name)
    return None if file is None else Path(str(resources.files(__package__).joinpath("sources", file)))
