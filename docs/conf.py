"""Sphinx configuration of promp's user guide and API reference.

Build (offline, warnings are errors): ``bash tools/build_docs.sh`` from the repository root,
which runs ``python -m sphinx -W --keep-going -b html docs docs/_build/html``. Needs the
``docs`` extra: ``pip install ".[docs]"``.

The API reference (``api.rst``) is generated here, at every build, from the ``__all__`` of the
public packages (the same list ``tools/check_docstrings.py`` validates), so a new export appears
without editing the docs. The gallery is built by sphinx-gallery from ``examples/*.py``; only
the files whose name starts with ``plot_`` are executed (``filename_pattern``), the others are
shown as code (they need MuJoCo or the LASA data, or run for minutes).
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "src"))
os.environ.setdefault("MPLBACKEND", "Agg")

import promp  # noqa: E402

project = "promp"
author = "promp developers"
copyright = "promp developers"
release = version = promp.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**/GALLERY_HEADER.rst"]
templates_path = ["_templates"]
myst_heading_anchors = 3

autosummary_generate = True
autodoc_default_options = {"members": False}
autodoc_typehints = "none"  # numpydoc documents the types
numpydoc_show_class_members = False  # the class template lists members with autodoc
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()  # tools/check_docstrings.py validates

html_theme = "pydata_sphinx_theme"
html_title = f"promp {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}

sphinx_gallery_conf = {
    "examples_dirs": os.path.join(ROOT, "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",  # execute only examples/plot_*.py (fast, no extras)
    "ignore_pattern": r"__init__\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}

# ---------------------------------------------------------------------------- API reference
PACKAGES = {
    "promp": "The public names of ``import promp``.",
    "promp.io": "Model files: the JSON codec and the versioned, kind-tagged file format.",
    "promp.io.demos": "Demonstration files: CSV, ``.npy`` and ``.npz`` (:func:`promp.read_demos`).",
    "promp.datasets": "Demonstration data: LASA handwriting and synthetic generators.",
    "promp.sim": "Simulation on a MuJoCo arm (the ``sim`` extra).",
    "promp.plotting": "Figures (the ``plot`` extra).",
}


def _public(module_name: str) -> list[str]:
    try:
        module = importlib.import_module(module_name)
    except ImportError:
        return []
    names = [n for n in getattr(module, "__all__", []) if not n.startswith("_")]
    return [
        n
        for n in names
        if inspect.isclass(getattr(module, n, None)) or callable(getattr(module, n, None))
    ]


def _write_api() -> None:
    seen: set[int] = set()  # an object re-exported by a later package is listed once
    lines = [
        "API reference",
        "=============",
        "",
        "Generated from the docstrings (numpydoc). Shapes put time first: a trajectory is",
        "``(n_steps, n_dofs)``, a state ``[q_1..q_D, qd_1..qd_D]``.",
        "",
    ]
    for name, blurb in PACKAGES.items():
        module = importlib.import_module(name) if _public(name) else None
        public = [n for n in _public(name) if id(getattr(module, n)) not in seen]
        seen.update(id(getattr(module, n)) for n in public)
        if not public:
            continue
        lines += [
            f"``{name}``",
            "-" * (len(name) + 4),
            "",
            blurb,
            "",
            f".. currentmodule:: {name}",
            "",
            ".. autosummary::",
            "   :toctree: generated",
            "",
        ]
        lines += [f"   {n}" for n in sorted(public, key=str.lower)]
        lines.append("")
    text = "\n".join(lines)
    path = os.path.join(HERE, "api.rst")
    old = open(path, encoding="utf-8").read() if os.path.exists(path) else None
    if text != old:  # rewriting an unchanged file would make Sphinx rebuild everything
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)


_write_api()
