"""Sphinx extension: numpydoc with its docstring template compiled once per build, not once per docstring.

numpydoc's ``get_doc_object`` (1.x) builds a new Jinja environment, and so compiles
``numpydoc_docstring.rst`` again, for every docstring it renders: on this site about 4,500
compilations, 22 s of an 80 s build (cProfile, 2026-12-22).  numpydoc's ``setup`` takes the
``get_doc_object`` to use (its ``get_doc_object_`` argument); this one is numpydoc's with the
template kept per builder.  Listed in ``conf.py`` instead of ``numpydoc``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpydoc
import numpydoc.numpydoc
from jinja2 import FileSystemLoader, Template
from jinja2.sandbox import SandboxedEnvironment
from numpydoc import docscrape
from numpydoc.docscrape_sphinx import SphinxClassDoc, SphinxFunctionDoc, SphinxObjDoc
from sphinx.application import Sphinx
from sphinx.jinja2glue import BuiltinTemplateLoader

_TEMPLATE_DIRS = [str(Path(numpydoc.__file__).parent / "templates")]
_templates: dict[object, Template] = {}


def _template(builder: Any) -> Template:
    """numpydoc's docstring template as numpydoc loads it (a theme may override it), compiled once."""
    if builder not in _templates:
        loader: BuiltinTemplateLoader | FileSystemLoader
        if builder is None:
            loader = FileSystemLoader(_TEMPLATE_DIRS)
        else:
            loader = BuiltinTemplateLoader()
            loader.init(builder, dirs=_TEMPLATE_DIRS)
        _templates[builder] = SandboxedEnvironment(loader=loader).get_template("numpydoc_docstring.rst")
    return _templates[builder]


def get_doc_object(
    obj: Any, what: str | None = None, doc: str | None = None, config: dict[str, Any] | None = None, builder: Any = None
) -> Any:
    """numpydoc's ``docscrape_sphinx.get_doc_object`` with the template from :func:`_template`."""
    config = {} if config is None else config
    config["template"] = _template(builder)
    return docscrape.get_doc_object(
        obj,
        what=what,
        doc=doc,
        config=config,
        class_doc=SphinxClassDoc,
        func_doc=SphinxFunctionDoc,
        obj_doc=SphinxObjDoc,
    )


def setup(app: Sphinx) -> dict[str, Any]:
    """Register numpydoc with :func:`get_doc_object`."""
    metadata: dict[str, Any] = numpydoc.numpydoc.setup(app, get_doc_object_=get_doc_object)
    return metadata
