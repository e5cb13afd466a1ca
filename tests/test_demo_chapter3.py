"""The demo writes every figure of chapter 3 (short horizon) and a summary; the CLI works."""

import subprocess
import sys

CHAPTER3_FIGURES = [
    "fig3_03_unit_circle.png", "fig3_04_parallel_start.png", "fig3_05_nominal_path.png", "fig3_06_states.png",
    "fig3_07_inputs.png", "fig3_08_noise_path.png", "fig3_09_noise_zoom.png", "fig3_10_unbalanced_path.png",
    "fig3_11_unbalanced_alpha.png", "fig3_12_torque_path.png", "fig3_13_torque_alpha.png",
    "fig3_14_torque_velocities.png", "fig3_15_pomet_path.png", "fig3_16_pomet_theta.png",
]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_chapter3_figures_written(quick_demo):
    """The quick demo's chapter-3 figures and summary (run once per session, conftest.quick_demo)."""
    summary = quick_demo.summary
    for name in CHAPTER3_FIGURES:
        path = quick_demo.outdir / name
        assert path.exists(), name
        data = path.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 5000, name
    assert "Chapter 3" in summary and (quick_demo.outdir / "summary.md").read_text() == summary


def test_cli_demo_subprocess(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "nonholo_ctrl.cli", "demo", str(out), "--quick", "--only",
                           "chapter3"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Chapter 3" in proc.stdout and "[chapter3]" in proc.stderr
    assert (out / "fig3_16_pomet_theta.png").exists()


def test_cli_rejects_unknown_experiment(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "nonholo_ctrl.cli", "demo", str(tmp_path), "--only", "nope"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and "only" in proc.stderr


def test_posture_example(tmp_path, capsys):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "examples"))
    try:
        import posture_stabilization
    finally:
        sys.path.pop(0)
    path = posture_stabilization.main(str(tmp_path))
    assert path.read_bytes()[:8] == PNG_MAGIC
    out = capsys.readouterr().out
    assert "k = 4.605, gamma = 1.293" in out
