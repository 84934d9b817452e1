"""
Validation in MuJoCo
====================

The toolkit's prediction of a push, checked on two MuJoCo models (extra ``[mujoco]``): the *twin*,
the two-link model generated as MJCF with a foot box on a floor (soft contact, μ = 0.7), and NAO's
multi-body model (both legs, knees held by a servo, torso-IMU sensing).  Both close the controller at
NAO's 10 ms DCM period with a zero-order hold; the push becomes a 10 ms force pulse of the same
impulse.  ``biped-balance validate`` runs a whole push grid this way (3 strategies x 25 impulses) and
reports the agreement.
"""

import matplotlib.pyplot as plt

import biped_balance as bb
from biped_balance.model.events import FailureCriteria
from biped_balance.model.pushes import Push
from biped_balance.mujoco import run_nao, run_twin

params = bb.preset("nao")
design = bb.lqr(bb.linearize(params, model="physical", actuation="ankle+hip"), Q=1.0, R=1.0)
controller = bb.lqr_controller(design, torque_limit=bb.NAO_TORQUE_LIMIT)
push = Push("impulse", 1.0, height=params.l1 + params.lc2)

toolkit = bb.simulate(
    params, controller, [0, 0, 0, 0], duration=3.0, period=0.01, push=push, criteria=FailureCriteria()
)
twin = run_twin(params, controller, [0, 0, 0, 0], duration=3.0, period=0.01, push=push)
nao = run_nao(controller, push=push, duration=3.0, period=0.01)
for name, run in (("toolkit (nonlinear)", toolkit), ("MuJoCo twin", twin), ("NAO multi-body", nao)):
    peak = abs(run.x[:, 0]).max()
    print(f"{name:20s} event {run.metrics.event}, peak |q1| {peak:.4f} rad")

# %%
fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
for name, run in (("toolkit", toolkit), ("twin", twin), ("NAO", nao)):
    axes[0].plot(run.t, run.x[:, 0], label=name)
    axes[1].plot(run.t, run.x[:, 1], label=name)
axes[0].set_ylabel("q1 (rad)")
axes[1].set_ylabel("q2 (rad)")
axes[1].set_xlabel("t (s)")
axes[0].legend()
axes[0].set_title("1 N·s at the trunk's CoM, combined LQR at 10 ms")
fig.tight_layout()
