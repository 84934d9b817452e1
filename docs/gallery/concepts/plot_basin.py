"""
Basin of attraction
===================

Every initial lean (q1, q2) on a grid, simulated in one batch on the compiled kernel with the
combined LQR at NAO's limits: the colour is the outcome (recovered, or the failure event that ended
the trial).  ``biped-balance basin`` draws the same map at any resolution, also over push impulse and
height (``--axes impulse,height``).
"""

import matplotlib.pyplot as plt

import biped_balance as bb
from biped_balance.reports.basin import plot_basin
from biped_balance.studies.search.basin import compute

basin = compute(bb.preset("nao"), "combined", axes=("q1", "q2"), grid=(31, 31))
fig, ax = plt.subplots(figsize=(6, 5))
plot_basin(basin, ax=ax)
print("recovered fraction:", round(float((basin.outcome == 0).mean()), 3))
