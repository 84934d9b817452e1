"""The planar NAO: the leg kinematics against MuJoCo's own forward kinematics."""

from __future__ import annotations

from typing import Any

import pytest
from numpy.testing import assert_allclose

mujoco = pytest.importorskip("mujoco")

from biped_balance.mujoco.step.planar import leg_angles, planar_nao_model  # noqa: E402


@pytest.fixture(scope="module")
def model() -> Any:
    return planar_nao_model()


def test_leg_angles_put_the_ankle_where_asked(model: Any) -> None:
    # MuJoCo's own forward kinematics of the right leg at the angles of the planar IK.
    data = mujoco.MjData(model)
    for dx, dz in ((0.05, -0.18), (-0.04, -0.19), (0.0, -0.16)):
        hip, knee, ankle = leg_angles(dx, dz, 0.0)
        mujoco.mj_resetData(model, data)
        for name, q in (("hip", hip), ("knee", knee), ("ankle", ankle)):
            data.qpos[model.jnt_qposadr[model.joint(f"r_{name}_pitch").id]] = q
        mujoco.mj_kinematics(model, data)
        a = data.xanchor[model.joint("r_ankle_pitch").id]
        h = data.xanchor[model.joint("r_hip_pitch").id]
        assert_allclose(a[[0, 2]] - h[[0, 2]], (dx, dz), atol=1e-9)
        foot = data.xquat[model.body("r_foot").id]
        assert_allclose(abs(foot[0]), 1.0, atol=1e-9)  # flat


def test_the_torso_moves_only_in_the_sagittal_plane(model: Any) -> None:
    names = [model.joint(j).name for j in range(3)]
    assert names == ["root_x", "root_z", "root_pitch"]
    assert model.nq == model.nv  # no free joint left (its quaternion would make nq > nv)
