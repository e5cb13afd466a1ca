"""Sphinx configuration of the nonholo_ctrl documentation (``bash run.sh docs`` builds it into docs/_build/html).

Nothing is downloaded at build time: intersphinx reads only the inventories shipped in ``docs/_inventories``
(``<name>.inv``; a project whose file is absent is not cross-linked), and the gallery runs the scripts of
``examples/`` with short horizons (``NONHOLO_EXAMPLES_QUICK=1``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ["NONHOLO_EXAMPLES_QUICK"] = "1"

from nonholo_api import write_api_pages  # noqa: E402

import nonholo_ctrl  # noqa: E402

write_api_pages(DOCS / "api")     # module pages; autosummary then writes one page per class and function

project = "nonholo_ctrl"
author = "nonholo_ctrl authors"
copyright = "2026, nonholo_ctrl authors"
release = nonholo_ctrl.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "nonholo_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_templates", "gallery/*.ipynb", "gallery/*.py", "gallery/*.zip", "**.md5",
                    "_inventories/**"]
templates_path = ["_templates"]
root_doc = "index"

# -- API pages ---------------------------------------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autosummary_ignore_module_all = True
autodoc_default_options = {"show-inheritance": True}
autodoc_typehints = "none"          # numpydoc's Parameters sections carry the types
autodoc_mock_imports: list[str] = []
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# -- intersphinx: shipped inventories only ---------------------------------------------------------------------
_INVENTORIES = {
    "python": "https://docs.python.org/3/",
    "numpy": "https://numpy.org/doc/stable/",
    "control": "https://python-control.readthedocs.io/en/0.10.2/",
    "fmpy": "https://fmpy.readthedocs.io/en/latest/",
    "pymavlink": "https://mavlink.io/en/mavgen_python/",
}
intersphinx_mapping = {name: (url, str(DOCS / "_inventories" / f"{name}.inv"))
                       for name, url in _INVENTORIES.items() if (DOCS / "_inventories" / f"{name}.inv").is_file()}
intersphinx_timeout = 1

# -- gallery -----------------------------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"\.py$",          # run every example
    "reset_argv": "nonholo_gallery.example_argv",            # each script writes its figures into its own folder ...
    "image_scrapers": ("matplotlib", "nonholo_gallery.file_scraper"),   # ... where this scraper picks them up
    "abort_on_example_error": True,
    "download_all_examples": False,
    "show_signature": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "copyfile_regex": "",
    "write_computation_times": False,      # (its page loads scripts from a CDN)
}

# -- myst (the errata pages and the README sections) ---------------------------------------------------------------
myst_heading_anchors = 3

# -- HTML --------------------------------------------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"nonholo_ctrl {release}"
html_static_path = ["_static"]
html_css_files = ["nonholo.css"]
html_theme_options = {
    "description": "Sørdalen's feedback laws for nonholonomic robots: Python, python-control, FMUs, MAVLink",
    "fixed_sidebar": True,
    "page_width": "1180px",
    "sidebar_width": "240px",
}
html_sidebars = {"**": ["about.html", "navigation.html", "searchbox.html"]}
