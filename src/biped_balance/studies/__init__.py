"""Studies: each a package of a spec, its trials, a frozen result.

:mod:`.search` (recoverable pushes, basin maps: used by several studies),
:mod:`.sweep` (design-space sweeps, their runner and executors, automatic
tuning), :mod:`.stepping` (stepping limits and the strategy map),
:mod:`.bound` (the trajectory-optimisation bound), :mod:`.validation` (against
MuJoCo), :mod:`.robustness` (scores under perturbation), :mod:`.errata`
(printed vs physical equations).
"""
