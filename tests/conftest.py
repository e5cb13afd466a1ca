"""Shared fixtures: headless plotting, the FMUs compiled once, the quick demo run once."""

import fcntl
import importlib
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")


import pytest

#: A folder the test processes of one run share (tests/shards.py sets it to a fresh one per run): each FMU is then
#: compiled once per run instead of once per process; unset, once per session in the session's temp folder.
SHARED_FMUS = "NONHOLO_TEST_FMU_DIR"


class _FmuCache:
    """Compiles each (name, FMI version) FMU once per test session (or once per run of tests/shards.py: the
    processes share ``$NONHOLO_TEST_FMU_DIR``, the first to need an FMU compiles it under a file lock), on first use."""

    def __init__(self, folder):
        self.folder = folder
        self.paths = {}

    def __getitem__(self, key):
        if key not in self.paths:
            from fmi_support import EXPORTS, VARIANTS

            from nonholo_ctrl.fmi import export

            name, version = key
            model, kwargs = VARIANTS[name] if name in VARIANTS else (name, EXPORTS[name])
            path = self.folder / f"{name}-fmi{version}.fmu"
            with open(self.folder / f"{name}-fmi{version}.lock", "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)  # another process compiling the same FMU: wait for its file
                if not path.exists():
                    partial = self.folder / f"{name}-fmi{version}.{os.getpid()}.part.fmu"
                    os.replace(export(model, partial, fmi_version=version, **kwargs), path)
            self.paths[key] = path
        return self.paths[key]


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """fmus[name, version] -> path of the FMU exported with fmi_support.EXPORTS[name] (compiled once)."""
    shared = os.environ.get(SHARED_FMUS)
    return _FmuCache(Path(shared) if shared else tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def bouncing_ball(tmp_path_factory):
    """bouncing_ball[version] -> path of the bouncing-ball test FMU (tests/fmus/bouncing_ball), compiled once."""
    from fmus.bouncing_ball.build import build

    folder = tmp_path_factory.mktemp("bouncing_ball")
    return {version: build(folder / f"bouncing_ball-fmi{version}.fmu", version) for version in (2, 3)}


class QuickDemo:
    """What one quick demo run (``run_all(outdir, quick=True)``) left: the tests of its figures and numbers share it.

    Attributes: ``outdir`` (the folder), ``summary`` (run_all's markdown), ``figures`` (file name -> the Figure
    that :func:`nonholo_ctrl.plots.save` wrote), ``lines[chapter]`` (what that chapter's ``run`` returned) and
    ``messages[chapter]`` (its progress messages).
    """

    def __init__(self, outdir):
        from nonholo_ctrl import plots
        from nonholo_ctrl.experiments import EXPERIMENTS, run_all

        self.outdir = outdir
        self.figures = {}
        self.lines = {}
        self.messages = {}
        original_save = plots.save

        def keep(fig, folder, name):
            path = original_save(fig, folder, name)
            self.figures[name] = fig
            return path

        mp = pytest.MonkeyPatch()
        mp.setattr(plots, "save", keep)
        for chapter, module_name in EXPERIMENTS.items():
            module = importlib.import_module(module_name)
            mp.setattr(module, "run", self._recording(chapter, module.run))
        try:
            self.summary = run_all(outdir, quick=True)
        finally:
            mp.undo()

    def _recording(self, chapter, run):
        def recorded(outdir, quick, progress):
            self.messages[chapter] = []

            def note(message):
                self.messages[chapter].append(message)
                progress(message)

            self.lines[chapter] = run(outdir, quick, note)
            return self.lines[chapter]

        return recorded


@pytest.fixture(scope="session")
def quick_demo(tmp_path_factory):
    """The quick demo, run once per session (about 35 s): a :class:`QuickDemo`."""
    return QuickDemo(tmp_path_factory.mktemp("demo"))
