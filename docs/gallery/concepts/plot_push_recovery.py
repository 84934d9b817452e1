"""
A push, the ZMP and the events that end a trial
===============================================

The combined LQR (Q = I, R = I, both joints) on NAO's two-link equivalent at NAO's torque limits
(6.05 N·m per lumped joint), pushed at the trunk's centre of mass.  Along the run the toolkit
computes the zero-moment point (ZMP, from the momentum rates of the bodies) and the centre of
pressure (CoP, from the wrench on the feet); they agree to 1e-12 m.  The foot stays flat while the
CoP is strictly inside the sole; a trial *fails* at the first of the events

* ``tip-toe`` / ``tip-heel``: the CoP reaches the toe / heel: the foot rotates;
* ``slip``: the horizontal ground reaction exceeds μ times the vertical one (μ = 0.7);
* ``lift-off``: the vertical ground reaction is no longer positive;
* ``joint-range``: a joint leaves NAO V5's range;
* ``diverged``: an angle beyond π/2 (the robot has fallen).

The same push, 2.5 times larger, ends in ``tip-toe`` at t = 0: the torque the LQR commands just
after the impulse (an instantaneous velocity jump, judged on the state just after it) already puts
the CoP past the toe.  Only the recovering run has a trajectory to plot.
"""

import matplotlib.pyplot as plt

import biped_balance as bb
from biped_balance.model.contact import balance_quantities
from biped_balance.model.events import FailureCriteria
from biped_balance.model.nao import NAO_FOOT
from biped_balance.model.pushes import Push

params = bb.preset("nao")
design = bb.lqr(bb.linearize(params, model="physical", actuation="ankle+hip"), Q=1.0, R=1.0)
controller = bb.lqr_controller(design, torque_limit=bb.NAO_TORQUE_LIMIT)
trunk_com = params.l1 + params.lc2  # push height above the ankle, m

runs = {}
for impulse in (1.0, 2.5):
    push = Push("impulse", impulse, height=trunk_com)
    traj = bb.simulate(params, controller, [0, 0, 0, 0], duration=3.0, dt=1e-3, push=push, criteria=FailureCriteria())
    runs[impulse] = traj
    m = traj.metrics
    print(f"{impulse} N·s: event {m.event} (at {m.event_time} s), return time {m.return_time} s, {len(traj.t)} samples")

# %%
# Angles, torques against the limit, and the ZMP against the sole.

fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
for impulse, traj in runs.items():
    if len(traj.t) < 2:
        continue
    bq = balance_quantities(traj.x, traj.u, params)
    label = f"{impulse} N·s ({traj.metrics.event})"
    axes[0].plot(traj.t, traj.x[:, 0], label=f"q1, {label}")
    axes[0].plot(traj.t, traj.x[:, 1], ls="--", label=f"q2, {label}")
    axes[1].plot(traj.t, traj.u[:, 0], label=f"ankle, {label}")
    axes[1].plot(traj.t, traj.u[:, 1], ls="--", label=f"hip, {label}")
    axes[2].plot(traj.t, bq.zmp, label=f"ZMP, {label}")
for sign in (1, -1):
    axes[1].axhline(sign * bb.NAO_TORQUE_LIMIT[0], color="k", lw=0.6, ls=":")
axes[2].axhline(NAO_FOOT.toe, color="tab:green", lw=1, label="toe")
axes[2].axhline(-NAO_FOOT.heel, color="tab:green", lw=1, ls="--", label="heel")
axes[0].set_ylabel("angle (rad)")
axes[1].set_ylabel("torque (N·m)")
axes[2].set_ylabel("x from ankle (m)")
axes[2].set_xlabel("t (s)")
for ax in axes:
    ax.legend(fontsize=6, loc="upper right")
fig.tight_layout()
