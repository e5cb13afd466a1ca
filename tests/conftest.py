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


def built_once(path, make):
    """``path``, made by ``make(partial_path)`` unless it exists; a file lock beside it makes a process that needs
    the same file while another builds it wait for that file instead of compiling its own.

    Parameters
    ----------
    path : Path
        The file (an FMU) to build once.
    make : callable
        ``make(partial)`` writes the file at ``partial`` (a path beside ``path``, renamed to it when done) and
        returns that path.

    Returns
    -------
    Path
        ``path``.
    """
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            os.replace(make(path.with_name(f"{path.stem}.{os.getpid()}.part{path.suffix}")), path)
    return path


def _fmu_folder(tmp_path_factory, name):
    """The session's folder for FMUs of one kind: under ``$NONHOLO_TEST_FMU_DIR`` when set, else a temp folder."""
    shared = os.environ.get(SHARED_FMUS)
    if not shared:
        return tmp_path_factory.mktemp(name)
    folder = Path(shared) / name
    folder.mkdir(parents=True, exist_ok=True)
    return folder


class _FmuCache:
    """Compiles each (name, FMI version) FMU once per test session (or once per run of tests/shards.py: the
    processes share ``$NONHOLO_TEST_FMU_DIR``, the first to need an FMU compiles it), on first use."""

    def __init__(self, folder):
        self.folder = folder
        self.paths = {}

    def __getitem__(self, key):
        if key not in self.paths:
            from fmi_support import EXPORTS, VARIANTS

            from nonholo_ctrl.fmi import export

            name, version = key
            model, kwargs = VARIANTS[name] if name in VARIANTS else (name, EXPORTS[name])
            self.paths[key] = built_once(self.folder / f"{name}-fmi{version}.fmu",
                                         lambda partial: export(model, partial, fmi_version=version, **kwargs))
        return self.paths[key]


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """fmus[name, version] -> path of the FMU exported with fmi_support.EXPORTS[name] (compiled once)."""
    return _FmuCache(_fmu_folder(tmp_path_factory, "fmus"))


@pytest.fixture(scope="session")
def bouncing_ball(tmp_path_factory):
    """bouncing_ball[version] -> path of the bouncing-ball test FMU (tests/fmus/bouncing_ball), compiled once."""
    from fmus.bouncing_ball.build import build

    folder = _fmu_folder(tmp_path_factory, "bouncing_ball")
    return {version: built_once(folder / f"bouncing_ball-fmi{version}.fmu",
                                lambda partial, version=version: build(partial, version)) for version in (2, 3)}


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
