"""IPOPT with the NLP's derivatives compiled to C once and cached by their source.

Compiled, the Lagrangian Hessian is about 10 times faster than CasADi's virtual
machine, but compiling one NLP's generated C (about 3 MB for the sagittal
bound's) takes the C compiler 2-5 s of CPU, every time a problem is built: each
``bound`` run builds three, each worker of ``--jobs 2`` its own.  So the C is
compiled once: CasADi writes it (``generate_dependencies``, the same functions
its ``jit`` option compiles: ``nlp_f``, ``nlp_g``, their gradients and the
Lagrangian Hessian), and the library is kept in a cache folder under the SHA-256
of that source, the compiler command, CasADi's version and the platform.  An
identical problem then loads the library (``nlpsol`` from a shared library, as
CasADi's guide describes for generated NLPs) instead of compiling again.  Any
change to the problem changes its C source, and so its name in the cache.

The cache folder is ``$BIPED_BALANCE_CACHE_DIR/nlp``, else ``$XDG_CACHE_HOME``
(default ``~/.cache``) ``/biped-balance/nlp``, else one in the temporary folder
(a read-only home).  A library is compiled in a private scratch folder and moved
into the cache in one step, so two processes building the same problem at once
each load a complete file.  Without a working C compiler the problem is solved
interpreted (the same answers, slower).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import shlex
import subprocess
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["cache_folder", "ipopt_solver"]

#: The compile command's flags: position-independent shared library, light optimisation
#: (``-O1``: higher levels take much longer on this much generated code for little gain).
FLAGS = ("-fPIC", "-shared", "-O1")


def cache_folder() -> Path | None:
    """The writable folder of compiled NLP libraries, created if needed; None if none is writable.

    Returns
    -------
    pathlib.Path or None
        ``$BIPED_BALANCE_CACHE_DIR/nlp``, else ``$XDG_CACHE_HOME/biped-balance/nlp``
        (``~/.cache`` by default), else ``<tmp>/biped-balance-nlp``: the first that can be
        written.
    """
    bases = []
    if os.environ.get("BIPED_BALANCE_CACHE_DIR"):
        bases.append(Path(os.environ["BIPED_BALANCE_CACHE_DIR"]) / "nlp")
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    bases += [Path(xdg) / "biped-balance" / "nlp", Path(tempfile.gettempdir()) / "biped-balance-nlp"]
    for base in bases:
        try:
            base.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=base):
                pass
        except OSError:
            continue
        return base
    return None


def _compiler() -> list[str]:
    """The C compiler command: ``$CC`` (split as a shell would) or ``cc``."""
    return shlex.split(os.environ.get("CC") or "cc")


def _library(solver: Any, ca: Any, folder: Path) -> Path:
    """The compiled library of ``solver``'s NLP functions in ``folder``, compiled now if not there yet."""
    with tempfile.TemporaryDirectory(prefix="biped-balance-jit-") as scratch:
        with contextlib.chdir(scratch):  # CasADi writes the source in the working folder
            solver.generate_dependencies("nlp.c")
        source = Path(scratch, "nlp.c").read_bytes()
        compiler = _compiler()
        key = hashlib.sha256()
        for part in (source, " ".join(compiler + list(FLAGS)).encode(), ca.__version__.encode()):
            key.update(part + b"\0")
        key.update(f"{platform.system()}-{platform.machine()}".encode())
        target = folder / f"nlp-{key.hexdigest()[:24]}.so"
        if not target.is_file():
            built = Path(scratch, "nlp.so")
            subprocess.run(
                [*compiler, *FLAGS, "nlp.c", "-o", built.name, "-lm"],
                cwd=scratch,
                check=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            # Into the cache in one step: another process sees no file or a whole one.
            handle, name = tempfile.mkstemp(dir=folder, prefix=".nlp-", suffix=".so")
            os.close(handle)
            part = Path(name)
            try:
                part.write_bytes(built.read_bytes())
                part.replace(target)
            finally:
                part.unlink(missing_ok=True)
    return target


def ipopt_solver(ca: Any, name: str, nlp: dict[str, Any], opts: dict[str, Any], *, compiled: bool) -> Any:
    """IPOPT on ``nlp`` through CasADi, its derivatives compiled (and cached) if ``compiled``.

    Parameters
    ----------
    ca : module
        The ``casadi`` module.
    name : str
        The solver's name.
    nlp : dict
        CasADi's NLP: ``x``, ``f``, ``g`` and optionally ``p``.
    opts : dict
        ``nlpsol`` options (IPOPT's under ``ipopt.``, callbacks).
    compiled : bool, keyword-only
        Compile the NLP's functions to C (a library from the cache when the same
        source was compiled before); False, or no C compiler or cache folder:
        CasADi's virtual machine.

    Returns
    -------
    casadi.Function
        The solver.
    """
    solver = ca.nlpsol(name, "ipopt", nlp, opts)
    folder = cache_folder() if compiled else None
    if folder is None:
        return solver
    try:
        library = _library(solver, ca, folder)
    except (OSError, subprocess.CalledProcessError):
        return solver  # no compiler, or it failed: interpreted, the same problem
    return ca.nlpsol(name, "ipopt", str(library), opts)
