"""The wheel carries the FMU C sources: build it, install it into a fresh venv, export there and validate."""

import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd, **kw):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600, **kw)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The project's wheel, built without dependencies from this tree."""
    out = tmp_path_factory.mktemp("wheel")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", out, ROOT])
    (path,) = out.glob("nonholo_ctrl-*.whl")
    return path


def test_wheel_contains_the_c_tree(wheel):
    """The shared layer, both FMI adapters, every model's C file and the FMI headers are package data."""
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    models = {p.name for p in (ROOT / "nonholo_ctrl" / "cmodel" / "c" / "models").glob("*.c")}
    assert len(models) == 11
    for rel in ["src/cosim.c", "src/cosim.h", "src/fmi2Functions.c", "src/fmi3Functions.c", "src/nh_math.h",
                "include/fmi2Functions.h", "include/fmi3Functions.h", *[f"models/{m}" for m in models]]:
        assert f"nonholo_ctrl/cmodel/c/{rel}" in names, rel


def test_fresh_venv_exports_circle_and_unicycle(wheel, tmp_path):
    """A fresh venv (its dependencies taken from this environment's site-packages through a .pth file, the
    project itself only from the wheel) exports circle (FMI 2 and 3) and unicycle with its CLI; fmpy validates."""
    env = tmp_path / "venv"
    venv.create(env, with_pip=False)  # pip runs from outside on the new interpreter (pip --python)
    py = env / "bin" / "python"
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "-q", wheel])
    where = _run([py, "-c", "import nonholo_ctrl.cmodel.compiler as c; print(c.C_ROOT)"], cwd=tmp_path).strip()
    assert where.startswith(str(env)), where
    cli = env / "bin" / "nonholo-ctrl"
    for name, fmi in (("circle", 2), ("circle", 3), ("unicycle", 2)):
        fmu = tmp_path / f"{name}{fmi}.fmu"
        _run([cli, "fmu", "export", name, "-o", fmu, "--fmi", fmi, "--param", "k=3" if name == "circle" else
              "axle_half_length=0.4"], cwd=tmp_path)
        problems = _run([py, "-c", f"from fmpy.validation import validate_fmu; print(validate_fmu({str(fmu)!r}))"],
                        cwd=tmp_path).strip()
        assert problems == "[]", problems


@pytest.mark.slow
def test_fresh_venv_with_dependencies_from_the_index(wheel, tmp_path):
    """The same with nothing shared: pip installs the wheel and its dependencies from the package index."""
    env = tmp_path / "venv"
    venv.create(env, with_pip=True)
    py = env / "bin" / "python"
    _run([py, "-m", "pip", "install", "-q", wheel])
    fmu = tmp_path / "circle.fmu"
    _run([env / "bin" / "nonholo-ctrl", "fmu", "export", "circle", "-o", fmu], cwd=tmp_path)
    problems = _run([py, "-c", f"from fmpy.validation import validate_fmu; print(validate_fmu({str(fmu)!r}))"],
                    cwd=tmp_path).strip()
    assert problems == "[]", problems
