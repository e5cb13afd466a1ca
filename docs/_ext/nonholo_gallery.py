"""sphinx-gallery hooks: every example gets its own output folder as its first argument, and the figures it
saves there (the examples close their figures after saving them) are picked up as the block's images."""

from __future__ import annotations

import shutil
from pathlib import Path

from sphinx_gallery.scrapers import figure_rst

OUT = Path(__file__).resolve().parents[1] / "_build" / "gallery-out"


def output_dir(src_file: str) -> Path:
    """The folder the example ``src_file`` writes its figures into during the build (created empty)."""
    return OUT / Path(src_file).stem


def example_argv(gallery_conf: dict, script_vars: dict) -> list[str]:
    """``sys.argv[1:]`` of an example: its output folder (emptied first)."""
    out = output_dir(script_vars["src_file"])
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    return [str(out)]


def file_scraper(block, block_vars: dict, gallery_conf: dict) -> str:
    """Move the PNG files the block wrote into its output folder to sphinx-gallery's image paths."""
    out = output_dir(block_vars["src_file"])
    found = sorted(out.glob("*.png")) if out.is_dir() else []
    images = []
    for png, target in zip(found, block_vars["image_path_iterator"], strict=False):
        shutil.move(png, target)
        images.append(target)
    return figure_rst(images, gallery_conf["src_dir"])
