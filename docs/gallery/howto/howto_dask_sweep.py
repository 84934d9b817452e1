"""
A sweep on a Dask cluster
=========================

A sweep spec (TOML, validated strictly) names a base robot and strategy, the *knobs* to vary and the
metrics to compute; points are grouped in chunks, each chunk one task that designs its points and
simulates their trials on the batch kernel.  With ``executor="dask"`` the chunks go to a Dask cluster
(extra ``[dask]``): a ``distributed.LocalCluster`` started here, or your own with
``scheduler="tcp://HOST:8786"``.  Only this process writes files (one Parquet file per finished
chunk, atomically), so the workers need no shared disk, and a rerun with ``resume=True`` computes only
what is missing.  On the command line:
``biped-balance sweep examples/weights.toml --executor dask --scheduler tcp://HOST:8786``.

Here a small version of ``examples/weights.toml``: 16 Sobol samples of the combined LQR's weights on
NAO, on a one-worker LocalCluster.
"""

import tempfile
import tomllib

from biped_balance.studies.sweep import parse_spec
from biped_balance.studies.sweep.runner import run_sweep

spec = parse_spec(
    tomllib.loads(
        """
name = "weights-small"
preset = "nao"
strategy = "combined"
metrics = ["push_forward", "push_backward", "spectral_abscissa"]
chunk_size = 8

[axes.q1]
sample = [0.01, 100.0]
log = true
[axes.r]
sample = [0.001, 100.0]
log = true

[sampling]
method = "sobol"
n = 16
seed = 1
"""
    )
)
print(f"{spec.n_points} points in {spec.n_chunks} chunks")


# %%
# Dask's worker processes start by importing the main module, so the work sits under the
# ``__main__`` guard, as in any script that starts a LocalCluster.
def main() -> None:
    with tempfile.TemporaryDirectory() as out:
        run = run_sweep(spec, out, executor="dask", workers=1, progress=False)
        print(f"computed {run.computed} chunks in {run.elapsed:.1f} s; {len(run.frame)} rows")
        print(run.frame.sort_values("push_backward", ascending=False).head(5).to_string(index=False))


if __name__ == "__main__":
    main()
