"""The chapter 6 demo module writes its figures and reports measured numbers."""

from __future__ import annotations

import re

FIGURES = [
    "fig6_02_z.png", "fig6_03_x1.png", "fig6_04_path.png", "fig6_05_u1.png", "fig6_06_u2.png",
    "fig6_07_tmw_x4.png", "fig6_08_tmw_path.png", "fig6_09_tmw_u1.png", "fig6_10_tmw_u2.png",
    "fig6_11_parking_1_trailer.png", "fig6_12_parking_2_trailers.png",
]


def test_quick_demo(quick_demo):
    """chapter6.run of the quick demo (run once per session, conftest.quick_demo)."""
    messages, lines = quick_demo.messages["chapter6"], quick_demo.lines["chapter6"]
    for name in FIGURES:
        assert (quick_demo.outdir / name).stat().st_size > 5000, name
    assert messages
    text = "\n".join(lines)
    norm = float(re.search(r"\|\|x\(60\)\|\| = ([0-9.e-]+);", text).group(1))
    assert norm < 1e-2
    assert "stayed inside" in text
    assert sum(line.startswith("- ") for line in lines) >= 7
