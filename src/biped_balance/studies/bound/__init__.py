"""The bound: the largest push any torque history recovers under a robot's limits, by trajectory optimisation.

Modules: :mod:`.study` (the search: :class:`~.study.BoundSettings` in,
:class:`~.study.BoundRecord` out), :mod:`.recovery_model` (the recovery
problem's modes, dynamics, limits and constraints), :mod:`.ocp` (the NLP on
CasADi + IPOPT), :mod:`.resimulation` (what certifies a solution: its torque
history replayed on the toolkit's simulator), :mod:`.records` (the
``bound.json`` files and the records shipped with the toolkit).
"""
