"""Shared fixtures: headless plotting."""

import matplotlib

matplotlib.use("Agg")


import pytest


class _FmuCache:
    """Compiles each (name, FMI version) FMU once per test session, on first use."""

    def __init__(self, folder):
        self.folder = folder
        self.paths = {}

    def __getitem__(self, key):
        if key not in self.paths:
            from fmi_support import EXPORTS, VARIANTS

            from nonholo_ctrl.fmi import export

            name, version = key
            model, kwargs = VARIANTS[name] if name in VARIANTS else (name, EXPORTS[name])
            self.paths[key] = export(model, self.folder / f"{name}-fmi{version}.fmu", fmi_version=version, **kwargs)
        return self.paths[key]


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """fmus[name, version] -> path of the FMU exported with fmi_support.EXPORTS[name] (compiled once)."""
    return _FmuCache(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def bouncing_ball(tmp_path_factory):
    """bouncing_ball[version] -> path of the bouncing-ball test FMU (tests/fmus/bouncing_ball), compiled once."""
    from fmus.bouncing_ball.build import build

    folder = tmp_path_factory.mktemp("bouncing_ball")
    return {version: build(folder / f"bouncing_ball-fmi{version}.fmu", version) for version in (2, 3)}
