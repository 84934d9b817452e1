"""
Tuning the weights
==================

``biped-balance tune`` searches log10 of the LQR weights (the four diagonal entries of Q and R = r I)
and, for ``lqr+pd``, the ankle PD gains, by ``scipy.optimize.differential_evolution`` (Sobol
initialisation, seeded, one vectorised batch per generation on the batch kernel).  The default
objective is the smaller of the forward and backward recoverable push at the trunk's centre of mass
on NAO's torque, velocity, joint and foot limits; a design whose spectral abscissa is above
``max_abscissa`` is infeasible.  The command's default is 20 generations; this page runs a quick
search of 3 on the combined LQR, which is enough to see it improve on Q = I, R = I.  The result is a
design that ``export`` writes as JSON, YAML or a C header and ``robustness`` scores under model
error, noise and delay.
"""

import matplotlib.pyplot as plt

from biped_balance.studies.sweep.tune import TuneSettings, default_variables, design_of, tune

settings = TuneSettings(strategy="combined", variables=default_variables("combined"), generations=3, popsize=3, seed=0)
result = tune(settings, start={"q1": 1.0, "q2": 1.0, "q3": 1.0, "q4": 1.0, "r": 1.0}, progress=False)

print(f"{result.evaluations} designs in {result.elapsed:.1f} s")
print("start (Q = I, R = I):", result.start.metrics["push_forward"], "/", result.start.metrics["push_backward"], "N·s")
print("best:", {k: round(v, 3) for k, v in result.best.knobs.items()})
print("best pushes:", result.best.metrics["push_forward"], "/", result.best.metrics["push_backward"], "N·s")
design = design_of(settings, result.best.knobs, name="tuned")
print("its gain K (2x4):\n", design.controller.K.round(3))

# %%
fig, ax = plt.subplots(figsize=(5, 3))
ax.plot([g.generation for g in result.history], [-g.best_objective for g in result.history], "o-")
ax.set_xlabel("generation")
ax.set_ylabel("best min(forward, backward) push (N·s)")
fig.tight_layout()
