"""Design-space sweeps: a strict TOML spec, its points, and their evaluation on the batch kernel.

A *knob* is one quantity a sweep can set: a model parameter (``m1`` … ``g``) or
a derived one (``lc1_ratio`` = lc1/l1, ``lc_ratio`` for both links,
``leg_trunk_ratio`` = l1/l2 at fixed l1 + l2, ``boot_mass``/``boot_height``),
a controller setting (``strategy``, ``q1`` … ``q4`` the diagonal of Q, ``r``,
``kp``, ``kd``, torque limits) or the disturbance of the nominal trial
(``push_impulse``, ``push_height``, ``x0_q1`` … ``x0_dq2``), and
``model_error`` (±fraction: the point's controller, designed on the nominal
robot, is then tried on ``trial.model_draws`` perturbed robots and every metric
records the worst case).  A spec gives
base values for knobs in ``[model]``, ``[controller]`` and ``[trial]`` and
varies some of them in ``[axes.<knob>]``:

.. code-block:: toml

    preset = "nao"
    strategy = "combined"
    metrics = ["return_time", "push_forward", "push_backward", "basin_area"]

    [axes.lc_ratio]
    linspace = [0.2, 0.8, 13]     # or values = [...], logspace = [start, stop, num]
    marks = [0.381966]            # drawn on the figures
    [axes.r]
    sample = [1e-3, 1e2]          # drawn jointly with the other sampled axes
    log = true
    [sampling]
    method = "sobol"              # or "random"
    n = 64
    seed = 0

The points are the Cartesian product of the grid axes (last axis fastest),
each combined with the ``[sampling] n`` joint samples of the sampled axes.
Model knobs are applied in a fixed order: the plain fields, then
``leg_trunk_ratio`` (masses kept, lc/l kept, inertias about the CoM scaled by
the square of the length ratio), then the lc ratios (inertias about the CoM
kept, as :func:`biped_balance.model.params.golden_section` does), then the boots
(:func:`biped_balance.model.params.add_boots`).

Every point is evaluated on the compiled batch kernel; a whole chunk of
points runs in a handful of batches (one nominal trial per point, the
recoverable-push search of :func:`biped_balance.studies.search.push.push_limits`, a
coarse basin map).  A point whose design fails (not stabilisable, a parameter
out of range) records the error in its ``error`` column and the chunk carries
on.  Execution, storage and resume are in :mod:`biped_balance.studies.sweep.runner`.

Modules: :mod:`.spec` (the spec's types, knobs, metrics, :class:`SpecError`),
:mod:`.parse` (reading and validating the TOML), :mod:`.sampling` (grid axes
and Sobol/random draws: the points of a chunk), :mod:`.points` (a point's robot
and controller), :mod:`.evaluate` (the metrics of many points on the kernel),
:mod:`.executor` (where tasks run: this process or Dask), :mod:`.runner`
(chunks as tasks, Parquet storage, resume), :mod:`.tune` (automatic tuning:
differential evolution over sweep points).
The names below are the public API; code inside the package imports them from
their modules.
"""

from biped_balance.studies.sweep.evaluate import DESIGN_ERRORS, evaluate_points, metric_columns
from biped_balance.studies.sweep.parse import load_spec, parse_spec
from biped_balance.studies.sweep.points import PointDesign, point_design
from biped_balance.studies.sweep.sampling import chunk_points
from biped_balance.studies.sweep.spec import KNOBS, METRICS, Axis, Sampling, SpecError, SweepSpec, TrialSpec, axis_marks

__all__ = [
    "DESIGN_ERRORS",
    "KNOBS",
    "METRICS",
    "Axis",
    "PointDesign",
    "Sampling",
    "SpecError",
    "SweepSpec",
    "TrialSpec",
    "axis_marks",
    "chunk_points",
    "evaluate_points",
    "load_spec",
    "metric_columns",
    "parse_spec",
    "point_design",
]
