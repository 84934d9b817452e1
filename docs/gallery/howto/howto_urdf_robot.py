"""
Your own robot from a URDF
==========================

Any humanoid described in URDF or MJCF gets its two-link equivalent from MuJoCo's own parser and
compiler (extra ``[mujoco]``): the feet are the subtree of each ankle pitch joint, the legs the
subtree of each hip pitch joint less the feet, the trunk the rest; lengths are measured along the
line from the mid-ankle to the mid-hip axis; inertias come from the composite rigid bodies; left and
right joints add in parallel (torque limits summed, velocity limits and ranges the tighter).  The
command line does the same with ``biped-balance robot import FILE --ankle-joints L,R --hip-joints L,R
--knee-joints L,R --out robot.toml``, and every command then takes ``--robot robot.toml``.

Here a small humanoid is written as URDF: a 3 kg torso, 1 kg thighs, 0.5 kg shins and 0.4 kg feet
with box soles.
"""

import tempfile
from pathlib import Path

import biped_balance as bb
from biped_balance.io.robot_file import read_robot, write_robot
from biped_balance.model.events import FailureCriteria
from biped_balance.model.pushes import Push
from biped_balance.mujoco.importer import import_robot


def inertial(mass, z, ixx, iyy, izz):
    return (
        f'<inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def leg(side, y):
    limit = '<limit lower="-1.0" upper="1.0" effort="{}" velocity="6.0"/>'
    parts = [
        f'<link name="{side}_thigh">{inertial(1.0, -0.15, 0.02, 0.018, 0.005)}</link>',
        f'<link name="{side}_shin">{inertial(0.5, -0.12, 0.004, 0.0035, 0.001)}</link>',
        f'<link name="{side}_foot">{inertial(0.4, -0.03, 0.0004, 0.0009, 0.001)}'
        '<collision><origin xyz="0.03 0 -0.04"/><geometry><box size="0.2 0.1 0.04"/></geometry></collision></link>',
    ]
    for name, parent, child, z, effort in (
        ("hip", "torso", "thigh", 0.0, 20),
        ("knee", "thigh", "shin", -0.3, 25),
        ("ankle", "shin", "foot", -0.3, 15),
    ):
        parent_link = parent if parent == "torso" else f"{side}_{parent}"
        parts.append(
            f'<joint name="{side}_{name}" type="revolute"><parent link="{parent_link}"/><child link="{side}_{child}"/>'
            f'<origin xyz="0 {y if name == "hip" else 0} {z}"/><axis xyz="0 1 0"/>{limit.format(effort)}</joint>'
        )
    return "".join(parts)


urdf = (
    '<robot name="toy"><link name="torso">'
    + inertial(3.0, 0.2, 0.05, 0.04, 0.03)
    + '<collision><origin xyz="0 0 0.25"/><geometry><box size="0.2 0.3 0.5"/></geometry></collision></link>'
    + leg("l", 0.1)
    + leg("r", -0.1)
    + "</robot>"
)

# %%
# Import it, write the robot file (TOML with its provenance) and read it back.
with tempfile.TemporaryDirectory() as tmp:
    source = Path(tmp) / "toy.urdf"
    source.write_text(urdf, encoding="utf-8")
    imported = import_robot(
        source, ankle_joints=("l_ankle", "r_ankle"), hip_joints=("l_hip", "r_hip"), knee_joints=("l_knee", "r_knee")
    )
    robot = read_robot(write_robot(imported.robot, Path(tmp) / "toy.toml"))
print(robot.params)
print("foot:", robot.foot)
print("torque limits (ankle, hip), N·m:", robot.torque_limit, " total mass:", round(imported.total_mass, 3), "kg")
for warning in imported.warnings:
    print("warning:", warning)

# %%
# The imported robot in the toolkit: the combined LQR at its own torque limits, a push at the
# trunk's centre of mass, judged on its own foot.
params = robot.params
design = bb.lqr(bb.linearize(params, model="physical", actuation="ankle+hip"), Q=1.0, R=1.0)
controller = bb.lqr_controller(design, torque_limit=robot.torque_limit)
push = Push("impulse", 1.0, height=params.l1 + params.lc2)
traj = bb.simulate(
    params,
    controller,
    [0, 0, 0, 0],
    duration=3.0,
    push=push,
    criteria=FailureCriteria(foot=robot.foot, joint_range=robot.joint_range),
)
print(f"1 N·s push: {traj.metrics.event}, return time {traj.metrics.return_time:.2f} s")
