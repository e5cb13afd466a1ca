"""The chapter-4 demo writes its figures and reports the measured numbers (quick mode)."""

from __future__ import annotations

import re

FIGURES = ("fig4_04_corridor_path.png", "fig4_05_alpha.png", "fig4_06_inputs.png",
           "fig4_rs_parallel_parking.png", "fig4_corridor_noise_wheels.png")


def test_chapter4_quick_run(quick_demo):
    """chapter4.run of the quick demo (run once per session, conftest.quick_demo)."""
    messages, lines = quick_demo.messages["chapter4"], quick_demo.lines["chapter4"]
    for name in FIGURES:
        assert (quick_demo.outdir / name).stat().st_size > 10_000
    assert len(messages) == 4  # one line per step: corridor, parking, noise, wheels
    text = "\n".join(lines)
    assert "d = [-1.0, -1.570796, -2.0, -1.570796, -1.0]" in text
    dist = float(re.search(r"max distance to the nominal path ([0-9.e+-]+), max \|alpha\|", text).group(1))
    assert dist < 0.02
    reversals = int(re.search(r"(\d+) speed reversals", text).group(1))
    assert reversals >= 1
    final = float(re.search(r"2 speed reversals.*final configuration error ([0-9.e+-]+)\.", text).group(1))
    assert final < 1e-3
