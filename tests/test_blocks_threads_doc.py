"""Issue 9 item 12: "one block per thread" is documented where blocks are described, and its cause holds."""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np

from nonholo_ctrl import blocks

README = Path(__file__).resolve().parents[1] / "README.md"


def test_one_block_per_thread_is_documented():
    assert "One block per thread" in blocks.__doc__
    text = README.read_text()
    section = text[text.index("## Block diagrams with python-control"):text.index("## Posture benchmark")]
    assert "One block per thread" in section


def test_python_control_keeps_the_run_parameters_on_the_system_object():
    """The reason: during a run with params=..., python-control keeps them on the system object itself, where a
    second thread's run would overwrite them."""
    seen = []

    def outfcn(t, x, u, params):
        seen.append(system._current_params["g"])
        return params["g"] * np.asarray(u)

    system = ct.nlsys(None, outfcn, inputs=1, outputs=1, dt=0.1, params={"g": 1.0}, name="gain")
    ct.input_output_response(system, np.arange(0, 0.3, 0.1), np.ones(3), params={"g": 3.0})
    assert seen and set(seen) == {3.0}
