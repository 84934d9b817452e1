"""The robustness study: how much of a design's push recovery survives perturbations of the robot.

Modules: :mod:`.spec` (the perturbation families, their levels, the spec),
:mod:`.trials` (what each family changes: a design's trial batches),
:mod:`.policies` (the policy strategies: MPC, capture point), :mod:`.study`
(the run: :func:`~.study.run_robustness` and its
:class:`~.study.RobustnessResult`).
"""
