"""
Balance strategies and the largest push each recovers
=====================================================

A strategy is a way of using the two joints (``biped_balance.control.strategies``):

* ``ankle``: the hip locked, the body a single inverted pendulum, an ankle LQR whose torque is
  clipped to keep the CoP on the sole;
* ``ankle-only``: an ankle LQR with a passive hip;
* ``hip``: the paper's case, an LQR on the hip alone (the ankle passive);
* ``combined``: an LQR on both joints;
* ``lqr+pd``: the hip LQR plus the paper's ankle PD of section 5;
* ``pd``: the ankle PD alone;
* ``mpc`` and ``capture-point``: policies, a QP per control step (extra ``[mpc]`` for the MPC).

For each, the largest push at the trunk's centre of mass (and, as "chosen", at the hip, l1 above
the ankle) that it recovers (no failure event, both angles back within the band) is found by a
batched bisection on the compiled kernel, forward and backward, at NAO's torque, velocity, joint and
foot limits.  The dashed lines are the
capture-point estimate of a point mass at the CoM: what any strategy that keeps the feet flat could
hope for.  ``biped-balance strategies`` makes the same table with every strategy.
"""

import matplotlib.pyplot as plt

import biped_balance as bb
from biped_balance.control.strategies import LQR_STRATEGIES
from biped_balance.reports import strategies

result = strategies.run(bb.preset("nao"), strategies=LQR_STRATEGIES, progress=False)
trunk = [row for row in result.rows if row.where == "trunk CoM"]
print(f"push at the trunk's CoM, {trunk[0].height:.3f} m above the ankle")
for row in trunk:
    print(f"{row.strategy:26s} {row.direction:9s} {row.impulse:6.3f} N·s   then: {row.failure}")
print("capture-point estimate (forward, backward):", [round(v, 3) for v in result.lip_estimate], "N·s")

# %%
fig, ax = plt.subplots(figsize=(10, 5.5), layout="constrained")
strategies.plot_push_limits(
    result.rows, lip=result.lip_estimate, bound=result.bound, where=strategies.where_labels(result), ax=ax
)
