"""Running a sweep: chunks as tasks on an executor, one Parquet file per finished chunk, resume.

Output folder layout::

    <out>/spec.json              the canonical spec, its hash, the toolkit version
    <out>/chunks/chunk-000000.parquet, ...   one file per finished chunk

A chunk file is written atomically (a temporary file renamed over the
target), so a run killed at any moment (``kill -9``, a lost worker) leaves
only whole chunks behind; ``resume=True`` (``sweep --resume``) continues such
a folder, skipping the finished chunks.  Without it an existing sweep folder is
refused, so that a rerun never silently mixes in old results.  Each chunk holds
a fixed set of point indices and is written by this process alone, once, so
no point can appear twice.  A folder holding a different spec, or written by
another toolkit version, is refused either way.

Executors (:mod:`biped_balance.studies.sweep.executor`): ``local`` evaluates the
chunks one after another in this process; ``dask`` sends one task per chunk
to a Dask cluster, a bounded number at a time, the spec scattered once; the
results come back to this process, which alone writes the files, so workers
need no shared file system.
"""

from __future__ import annotations

import io as _io
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biped_balance import __version__
from biped_balance.io.files import atomic_write_bytes, write_json
from biped_balance.studies.sweep.evaluate import evaluate_points
from biped_balance.studies.sweep.executor import Executor, ExecutorKind, ExtraMissing
from biped_balance.studies.sweep.sampling import chunk_points
from biped_balance.studies.sweep.spec import SpecError, SweepSpec

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SweepRun", "SweepStore", "evaluate_chunk", "read_sweep", "run_sweep"]


def _pyarrow() -> Any:
    try:
        import pandas  # noqa: F401  (pyarrow's to_pandas needs it)
        import pyarrow
        import pyarrow.parquet
    except ImportError as exc:
        raise ExtraMissing(
            f"sweeps need the [sweep] extra ({exc.name} is missing): pip install 'biped-balance[sweep]'"
        ) from None
    return pyarrow


def evaluate_chunk(spec_data: dict[str, Any], chunk: int) -> dict[str, list[Any]]:
    """One task: evaluate chunk ``chunk`` of the spec (given as :meth:`SweepSpec.as_dict`).

    Parameters
    ----------
    spec_data : dict of str to Any
        The spec as ``SweepSpec.as_dict`` gives it (plain data: cheap to send to a worker).
    chunk : int
        The chunk's number, 0 … ``n_chunks - 1``.

    Returns
    -------
    dict of str to list
        The chunk's result columns (:func:`~biped_balance.studies.sweep.evaluate.evaluate_points`).
    """
    spec = SweepSpec.from_dict(spec_data)
    return evaluate_points(spec, chunk_points(spec, chunk))


class SweepStore:
    """The output folder of one spec."""

    def __init__(self, folder: str | Path, spec: SweepSpec) -> None:
        self.folder = Path(folder)
        self.spec = spec
        self.chunks = self.folder / "chunks"

    def open(self, *, resume: bool = False) -> None:
        """Create the folder, or check that it holds this spec (written by this toolkit version).

        An existing sweep folder of this spec is refused unless ``resume``.

        Parameters
        ----------
        resume : bool, keyword-only
            Accept an existing folder of this spec (its finished chunks are kept).

        Raises
        ------
        SpecError
            A folder of another spec or toolkit version, one that is not a sweep folder, an
            existing sweep without ``resume``, or a folder that cannot be written.
        """
        meta = self.folder / "spec.json"
        try:
            if meta.exists():
                self._check(meta)
                if not resume:
                    raise SpecError(
                        f"{self.folder} already holds this sweep ({len(self.done())} of {self.spec.n_chunks} "
                        "chunks finished); pass --resume to continue it, --force to start over, or use another --out"
                    )
            elif self.folder.exists() and any(p.name != "chunks" for p in self.folder.iterdir()):
                raise SpecError(f"{self.folder} exists and is not a sweep folder; use another --out")
            else:
                # spec.json first: a folder never holds chunks without the spec they belong to
                self.folder.mkdir(parents=True, exist_ok=True)
                write_json(
                    meta,
                    {
                        "hash": self.spec.hash,
                        "toolkit": __version__,
                        "n_points": self.spec.n_points,
                        "n_chunks": self.spec.n_chunks,
                        "spec": self.spec.as_dict(),
                    },
                )
            self.chunks.mkdir(exist_ok=True)
            for stale in self.chunks.glob(".chunk-*.tmp"):  # left by a run killed mid-write
                stale.unlink(missing_ok=True)
        except OSError as exc:
            raise SpecError(f"cannot use output folder {self.folder}: {exc.strerror or exc}") from None

    def _check(self, meta: Path) -> None:
        try:
            stored = json.loads(meta.read_text(encoding="utf-8"))
            stored_hash, stored_version = stored["hash"], stored["toolkit"]
        except (OSError, ValueError, KeyError):
            raise SpecError(f"{meta} is not a sweep's spec.json; use another --out") from None
        if stored_hash != self.spec.hash:
            raise SpecError(
                f"{self.folder} holds results of a different spec (hash {stored_hash[:12]} != "
                f"{self.spec.hash[:12]}); use another --out or delete the folder"
            )
        if stored_version != __version__:
            raise SpecError(
                f"{self.folder} was written by biped-balance {stored_version}, this is {__version__}; "
                "results could differ: use another --out"
            )

    def path(self, chunk: int) -> Path:
        """The Parquet file of chunk ``chunk``.

        Parameters
        ----------
        chunk : int
            The chunk's number.

        Returns
        -------
        Path
            ``<folder>/chunks/chunk-NNNNNN.parquet`` (whether or not it exists).
        """
        return self.chunks / f"chunk-{chunk:06d}.parquet"

    def size(self, chunk: int) -> int:
        """Points in chunk ``chunk`` (the last may be short).

        Parameters
        ----------
        chunk : int
            The chunk's number, 0 … ``n_chunks - 1``.

        Returns
        -------
        int
            The number of points (rows) the chunk holds.
        """
        return min(self.spec.chunk_size, self.spec.n_points - chunk * self.spec.chunk_size)

    def done(self) -> set[int]:
        """Chunks already written and readable with the right number of rows (others are recomputed)."""
        pa = _pyarrow()
        out = set()
        for chunk in range(self.spec.n_chunks):
            p = self.path(chunk)
            if not p.exists():
                continue
            try:
                rows = pa.parquet.read_metadata(p).num_rows
            except (OSError, pa.ArrowException):
                continue  # unreadable: rewritten (atomically) by this run
            if rows == self.size(chunk):
                out.add(chunk)
        return out

    def write(self, chunk: int, columns: dict[str, list[Any]]) -> Path:
        """Write chunk ``chunk``'s ``columns`` atomically; return its file.

        Parameters
        ----------
        chunk : int
            The chunk's number.
        columns : dict of str to list
            The result columns, equal lengths (:func:`evaluate_chunk`).

        Returns
        -------
        Path
            The chunk's Parquet file (``path(chunk)``).
        """
        pa = _pyarrow()
        table = pa.table(columns)
        sink = _io.BytesIO()
        pa.parquet.write_table(table, sink)
        return atomic_write_bytes(self.path(chunk), sink.getvalue())


def read_sweep(folder: str | Path) -> pd.DataFrame:
    """All finished points of a sweep folder as one pandas DataFrame, sorted by point.

    Parameters
    ----------
    folder : str or Path
        A sweep's output folder.

    Returns
    -------
    pandas.DataFrame
        One row per finished point: ``point``, the axes, the metric columns and ``error``.

    Raises
    ------
    SpecError
        No finished chunk, an unreadable chunk file, or duplicate points.
    """
    pa = _pyarrow()
    chunks = sorted((Path(folder) / "chunks").glob("chunk-*.parquet"))
    if not chunks:
        raise SpecError(f"{folder} holds no finished chunks")
    try:
        tables = [pa.parquet.read_table(p) for p in chunks]
    except (OSError, pa.ArrowException) as exc:
        raise SpecError(f"{folder}: a chunk file is unreadable ({exc}); rerun the sweep to recompute it") from None
    table = pa.concat_tables(tables, promote_options="default")
    frame = table.to_pandas().sort_values("point", kind="stable").reset_index(drop=True)
    if frame["point"].duplicated().any():
        raise SpecError(f"{folder} holds duplicate points; the folder was edited by hand")
    return frame


@dataclass(frozen=True, eq=False)
class SweepRun:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    folder : Path
    frame : pandas.DataFrame or None
        Every finished point (sorted), from the folder; None if no chunk has finished.
    skipped : int
        Chunks found finished and not recomputed.
    computed : int
        Chunks computed by this run.
    failed : dict of int to str
        Chunks whose task raised (left to a rerun).
    elapsed : float
        s.
    """

    folder: Path
    frame: pd.DataFrame | None
    skipped: int
    computed: int
    failed: dict[int, str]
    elapsed: float


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    executor: ExecutorKind | str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
    on_chunk: Callable[[int], None] | None = None,
) -> SweepRun:
    """Evaluate every chunk of ``spec`` not yet in ``out`` and return the whole table.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out : path
        Output folder (created; an existing one must hold the same spec, and needs ``resume``).
    executor : {"local", "dask"}, keyword-only
        Where the chunks run (:class:`~biped_balance.studies.sweep.executor.Executor`).
    scheduler : str, optional, keyword-only
        ``tcp://host:port`` of a running Dask scheduler (``dask`` only);
        default: start a LocalCluster.
    workers : int, optional, keyword-only
        LocalCluster worker processes.
    resume : bool
        Continue an existing folder of this spec: its finished chunks are kept, the rest computed.
    progress : bool
        Show a tqdm bar (points, points/s, ETA) on stderr.
    on_chunk : callable, optional
        Called with each chunk's index once its file is written (e.g. to report progress elsewhere).

    Returns
    -------
    SweepRun
        The folder, every finished point, and the chunks skipped, computed and failed.

    Raises
    ------
    SpecError
        A bad executor choice, or an output folder that cannot be used (see :meth:`SweepStore.open`).
    """
    pool = Executor(executor, scheduler=scheduler, workers=workers)
    start = time.perf_counter()
    store = SweepStore(out, spec)
    store.open(resume=resume)
    done = store.done()
    pending = [c for c in range(spec.n_chunks) if c not in done]
    with pool:
        failed = _compute(
            store, pool, pending, initial=sum(store.size(c) for c in done), progress=progress, on_chunk=on_chunk
        )
    return SweepRun(
        folder=store.folder,
        frame=read_sweep(store.folder) if store.done() else None,
        skipped=len(done),
        computed=len(pending) - len(failed),
        failed=failed,
        elapsed=time.perf_counter() - start,
    )


def _compute(
    store: SweepStore,
    pool: Executor,
    pending: list[int],
    *,
    initial: int,
    progress: bool,
    on_chunk: Callable[[int], None] | None,
) -> dict[int, str]:
    """Run the pending chunks on the open executor, writing each as it arrives; the failures by chunk."""
    from tqdm import tqdm

    spec = store.spec
    failed: dict[int, str] = {}
    bar = tqdm(
        total=spec.n_points,
        initial=initial,
        unit="pt",
        desc=spec.name,
        disable=not progress or not pending,
        dynamic_ncols=True,
    )
    with bar:
        for i, result in pool.stream(evaluate_chunk, spec.as_dict(), ((c,) for c in pending)):
            chunk = pending[i]
            if isinstance(result, Exception):
                failed[chunk] = f"{type(result).__name__}: {result}"
            else:
                store.write(chunk, result)
                if on_chunk is not None:
                    on_chunk(chunk)
            bar.update(store.size(chunk))
    return failed
