"""``--backend`` of ``nonholo-ctrl simulate`` and ``nonholo-ctrl campaign``: the C backend gives the numpy run's
numbers, says it ran, overrides a campaign spec's backend, and is refused in one line where it cannot run."""

import re

import pytest

from nonholo_ctrl.cli import main

START = "-0.05,1,1.5707963267948966"


@pytest.fixture(autouse=True)
def kernel_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


def _errors(out: str) -> tuple[float, float]:
    found = re.search(r"final position error ([0-9.e+-]+) m, heading error ([0-9.e+-]+) rad", out)
    assert found, out
    return float(found.group(1)), float(found.group(2))


def test_simulate_backend(capsys):
    """--backend c prints the numpy run's errors (to the printed digits) and names the C backend; c with Euler
    exits 2 with one line; auto with Euler runs numpy."""
    runs = {}
    for backend in ("numpy", "c"):
        assert main(["simulate", "--law", "circle", "--start", START, "--t-final", "5", "--backend", backend]) == 0
        runs[backend] = capsys.readouterr().out
    assert _errors(runs["c"]) == _errors(runs["numpy"])
    assert ", C backend:" in runs["c"] and "C backend" not in runs["numpy"]
    assert main(["simulate", "--law", "circle", "--start", START, "--t-final", "1", "--method", "euler",
                 "--backend", "auto"]) == 0
    assert "C backend" not in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--law", "circle", "--start", START, "--t-final", "1", "--method", "euler",
              "--backend", "c"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "backend='c' cannot run this loop: method='euler'" in err[0]


SPEC = """law = "circle"
horizon = 1.0
dt = 0.01
method = "{method}"
chunk = 5
[starts]
kind = "ring"
n = 10
"""


def test_campaign_backend_overrides_the_spec(tmp_path, capsys):
    """--backend c on a numpy spec runs the kernels (the results under another spec hash, the same numbers to
    1e-10); --backend c on an Euler spec is a bad spec in one line (exit 2)."""
    import numpy as np
    import pyarrow.parquet as pq

    spec = tmp_path / "ring.toml"
    spec.write_text(SPEC.format(method="exact"))
    outs = {b: tmp_path / b for b in ("numpy", "c")}
    for backend, out in outs.items():
        assert main(["campaign", str(spec), "-o", str(out), "--scheduler", "serial", "--backend", backend]) == 0
    capsys.readouterr()
    a, b = (pq.read_table(out / "tasks").sort_by([("cell", "ascending"), ("start", "ascending")])
            for out in outs.values())
    assert a.num_rows == b.num_rows == 10
    np.testing.assert_allclose(b.column("qf_x").to_numpy(), a.column("qf_x").to_numpy(), rtol=0, atol=1e-10)
    assert '"backend": "c"' in (outs["c"] / "campaign.json").read_text()
    spec.write_text(SPEC.format(method="euler"))
    assert main(["campaign", str(spec), "-o", str(tmp_path / "bad"), "--scheduler", "serial", "--backend", "c"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "backend 'c' runs method 'exact' only" in err[0]
