"""Sphinx extension: a name written as the module imports it resolves to where it is documented.

Docstrings and type hints say ``Controller`` or ``FloatArray`` as the module that uses them imports
them; Sphinx looks only for ``<module>.Controller``.  On a missing Python reference this looks the
name up in the referring module's namespace: an object of biped_balance resolves to its home (its
``__module__`` and ``__qualname__``, or, for a constant, the documented name bound to the same
object); an object from outside the package (numpy, the standard library) is shown as plain text,
since the site builds offline without intersphinx.  Anything else stays a dangling reference, which
the build (``-W``, ``nitpicky``) turns into an error.

A type alias declared only for the type checker (``Name: TypeAlias = ...`` under ``TYPE_CHECKING``)
has no run-time object to document and is shown as plain text.

Docstrings also write ``|q|`` for an absolute value; reST reads that as a substitution, so bars
around a term with no blank at either end are escaped before parsing.
"""

from __future__ import annotations

import importlib
import inspect
import re
from typing import Any, TypeVar

from docutils import nodes
from sphinx.addnodes import pending_xref
from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment

_ABS = re.compile(r"(?<![`\\|A-Za-z0-9_])\|(\S(?:[^|`\n]*?\S)?)\|(?![`|A-Za-z0-9_])")
_MISSING = object()
_ROLE_TYPES = {
    "func": {"function", "method", "classmethod", "staticmethod"},
    "meth": {"method", "classmethod", "staticmethod"},
    "class": {"class", "exception"},
    "exc": {"exception", "class"},
    "data": {"data", "attribute"},
    "attr": {"attribute", "property", "data"},
    "mod": {"module"},
}


def _lookup(dotted: str) -> Any:
    """The object named ``dotted`` (a module, then attributes), or _MISSING."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr, _MISSING)
            if obj is _MISSING:
                return _MISSING
        return obj
    return _MISSING


def _home(env: BuildEnvironment, obj: Any, leaf: str) -> str | None:
    """Where ``obj`` is documented in the package, '' for an object from outside, None if unknown."""
    if isinstance(obj, TypeVar):
        return ""  # a type parameter: plain text
    if isinstance(obj, type(importlib)):
        return obj.__name__ if obj.__name__.startswith("biped_balance") else ""
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if isinstance(module, str) and isinstance(qualname, str) and "<" not in qualname:
        return f"{module}.{qualname}" if module.startswith("biped_balance") else ""
    if isinstance(module, str) and not module.startswith("biped_balance"):
        return ""  # e.g. NDArray[np.float64]: a generic alias from numpy
    for name, _ in _by_leaf(env.domains["py"].objects).get(leaf, ()):  # a constant: the documented name bound to it
        if _lookup(name) is obj:
            return name
    return None


def _resolve(app: Sphinx, env: BuildEnvironment, node: pending_xref, contnode: nodes.Element) -> Any:
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    if "[" in target or "]" in target or target.rsplit(".", 1)[-1].startswith("_"):
        return contnode  # a fragment of a generic type expression, or a private name: plain text
    scopes = [node.get("py:module"), node.get("py:class") and f"{node.get('py:module')}.{node.get('py:class')}"]
    for scope in [s for s in scopes if s] + [None]:
        obj = _lookup(f"{scope}.{target}" if scope else target)
        if obj is _MISSING:
            continue
        home = _home(env, obj, target.rsplit(".", 1)[-1])
        if home == "":
            return contnode
        if home and home != target:
            domain = env.domains["py"]
            for reftype in (node["reftype"], "obj"):
                new = domain.resolve_xref(env, node["refdoc"], app.builder, reftype, home, node, contnode)
                if new is not None:
                    return new
    if "." not in target:  # a bare name the module does not bind at run time (a TYPE_CHECKING import)
        domain = env.domains["py"]
        types = _ROLE_TYPES.get(node["reftype"])
        homes = [
            name
            for name, entry in _by_leaf(domain.objects).get(target, ())
            if not entry.aliased and (types is None or entry.objtype in types)
        ]
        if len(homes) == 1:
            return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], homes[0], node, contnode)
        if _type_checking_alias(node.get("py:module"), target):
            return contnode
    return None


_leaves: dict[int, tuple[int, dict[str, list[tuple[str, Any]]]]] = {}


def _by_leaf(objects: dict[str, Any]) -> dict[str, list[tuple[str, Any]]]:
    """The documented objects by their last dotted part (kept while their number is unchanged: one
    pass over ~6,000 names per reference was a tenth of the write phase)."""
    count, index = _leaves.get(id(objects), (-1, {}))
    if count != len(objects):
        index = {}
        for name, entry in objects.items():
            if "." in name:
                index.setdefault(name.rsplit(".", 1)[-1], []).append((name, entry))
        _leaves[id(objects)] = (len(objects), index)
    return index


def _type_checking_alias(module_name: str | None, name: str) -> bool:
    """Whether ``module_name`` declares ``name: TypeAlias = ...`` (under TYPE_CHECKING: no run-time object)."""
    module = _lookup(module_name) if module_name else _MISSING
    try:
        source = inspect.getsource(module)
    except (TypeError, OSError):
        return False
    return re.search(rf"(?m)^\s*{re.escape(name)}\s*:\s*TypeAlias\s*=", source) is not None


def _escape_bars(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    for i, line in enumerate(lines):
        if "|" in line and ":math:" not in line:
            parts = line.split("``")  # odd parts are inline literals: left alone
            lines[i] = "``".join(_ABS.sub(r"\\|\1\\|", p) if k % 2 == 0 else p for k, p in enumerate(parts))


def setup(app: Sphinx) -> dict[str, object]:
    """Register the resolver (``missing-reference``) and the bar escaping (``autodoc-process-docstring``)."""
    app.connect("missing-reference", _resolve)
    app.connect("autodoc-process-docstring", _escape_bars, priority=400)
    return {"version": "1", "parallel_read_safe": True}
