"""Searches on the batch kernel that several studies use: recoverable pushes and basins of attraction.

Modules: :mod:`.push` (the largest impulse a controller recovers, by
simulation; its capture-point estimate), :mod:`.basin` (the outcome of a
strategy over a 2-D grid of initial states or pushes).  The sweeps
(:mod:`biped_balance.studies.sweep`), the stepping limits
(:mod:`biped_balance.studies.stepping`), the explorer and the reports call them.
"""
