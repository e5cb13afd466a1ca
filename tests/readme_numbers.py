"""The measured numbers of README.md, each recomputed from the command named next to it.

In README.md a measured number is written ``<!--v:KEY-->VALUE<!--/v-->`` (the comments do not render). FACTS maps
KEY to the source that prints it (a demo chapter, a benchmark) and to a function that picks VALUE out of what that
source prints, formatted as the README shows it. ``tests/test_readme_numbers.py`` compares the two (sources marked
slow run under ``bash run.sh slow``); ``bash run.sh readme`` rewrites every marked value from fresh runs:

    python tests/readme_numbers.py [--check] [--timings] [SOURCE ...]

Timing sources (machine-dependent) are refreshed only with ``--timings`` and never compared.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"
MARK = re.compile(r"<!--v:(?P<key>[\w.\-]+)-->(?P<value>.*?)<!--/v-->")


@dataclass(frozen=True)
class Source:
    """A command whose printed output the README quotes."""

    command: str  # as the README names it
    produce: Callable[[Path], str]  # runs it into a folder, returns what it prints
    slow: bool = False
    timing: bool = False


def _demo(chapter: str) -> Callable[[Path], str]:
    def produce(out: Path) -> str:
        from nonholo_ctrl.experiments import run_all

        return run_all(out, only=[chapter])

    return produce


def _bench(name: str) -> Callable[[Path], str]:
    def produce(out: Path) -> str:
        from nonholo_ctrl.bench import run_benchmark

        return run_benchmark(name, out)

    return produce


SOURCES: dict[str, Source] = {
    "chapter4": Source("bash run.sh demo", _demo("chapter4"), slow=True),
    "chapter6": Source("bash run.sh demo", _demo("chapter6")),
    "posture": Source("bash run.sh bench posture", _bench("posture"), slow=True),
    "blocks": Source("bash run.sh bench blocks", _bench("blocks"), slow=True, timing=True),
    "terminal": Source("bash run.sh bench terminal", _bench("terminal"), slow=True),
    "kernels-python": Source("bash run.sh bench kernels-python", _bench("kernels-python"), slow=True, timing=True),
}


# ---- extractors ----------------------------------------------------------------------------------------------
def rx(pattern: str, group: int = 1) -> Callable[[str], str]:
    """The ``group`` of the one match of ``pattern`` in the printed text."""

    def pick(text: str) -> str:
        found = list(re.finditer(pattern, text))
        if len(found) != 1:
            raise LookupError(f"pattern {pattern!r} matches {len(found)} times in the output")
        return found[0].group(group)

    return pick


def _table(text: str) -> list[dict[str, str]]:
    """Rows of the first markdown table in ``text`` as dicts keyed by the header cells."""
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    return [dict(zip(head, (c.strip() for c in ln.strip("|").split("|")), strict=True)) for ln in lines[2:]]


def cell(law: str, start: str, column: str) -> Callable[[str], str]:
    """One cell of the posture table."""

    def pick(text: str) -> str:
        rows = [r for r in _table(text) if r["law"] == law and r["start"] == start]
        if len(rows) != 1:
            raise LookupError(f"posture table has {len(rows)} rows for {law!r}, {start!r}")
        return rows[0][column]

    return pick


def noise_cell(law: str, sigma: str, column: str, part: int | None = None) -> Callable[[str], str]:
    """One cell of the terminal-mode noise table (``part`` picks one of "p50 / p99 / max")."""

    def pick(text: str) -> str:
        rows = [r for r in _table(text) if r["law"] == law and r["sigma"] == sigma]
        if len(rows) != 1:
            raise LookupError(f"noise table has {len(rows)} rows for {law!r}, sigma {sigma}")
        value = rows[0][column]
        return value if part is None else value.split(" / ")[part]

    return pick


def kernel_ratio(law: str, batch: str) -> Callable[[str], str]:
    """before / kernel of the validate-once benchmark, one decimal."""

    def pick(text: str) -> str:
        rows = [r for r in _table(text) if r["law"] == law and r["batch"] == batch]
        return f"{float(rows[0]['before / kernel']):.1f}"

    return pick


def span(law: str, column: str, exclude: tuple[str, ...] = ()) -> Callable[[str], str]:
    """"lo–hi": the smallest and largest cell of ``column`` over the starts of ``law`` (without ``exclude``)."""

    def pick(text: str) -> str:
        cells = [r[column] for r in _table(text) if r["law"] == law and r["start"] not in exclude]
        values = sorted(cells, key=float)
        return f"{values[0]}–{values[-1]}"

    return pick


def ratio(a: Callable[[str], str], b: Callable[[str], str], fmt: str) -> Callable[[str], str]:
    """a / b of two extracted numbers, formatted."""
    return lambda text: format(float(a(text)) / float(b(text)), fmt)


CIRCLE, FAST, POMET, POLAR = ("circle (gamma 1.3, k 4.6)", "circle, speed-matched (gamma 3.9, k 15)",
                              "Pomet (lambda 40, a 2.1)", "polar (9, 15, -3), flip")
PARALLEL, ROTATION = "parallel (0, 1, 0)", "rotation (0, 0, pi/2)"
T_SETTLE, HEADING = "time to 1e-3 [s]", "final heading err."
_POS, _HEAD = "position p50 / p99 / max [m]", "heading p50 / p99 / max [rad]"
_NOISE_COLUMNS = (("pos50", _POS, 0), ("pos99", _POS, 1), ("posmax", _POS, 2), ("head50", _HEAD, 0),
                  ("head99", _HEAD, 1), ("conv", "converged", None), ("toggles", "max toggles", None))
#: the cells of the noise table the README quotes
_QUOTED = {f"{tag}.{key}" for tag in ("printed", "s002", "s01", "s05", "s05wide")
           for key in ("pos50", "pos99", "head50", "head99", "conv")}
_QUOTED |= {"s01.posmax", "s01.toggles", "s05.toggles"}
_N5 = r"- n = 5, 8 starts.*?"
_N6 = r"- n = 6, 8 starts.*?"

FACTS: dict[str, tuple[str, Callable[[str], str]]] = {
    # chapter 4 (section 4.3 corridor, Reeds-Shepp parking, noise and wheel errors)
    "corridor.dist": ("chapter4", rx(r"afterwards max distance to the nominal path ([0-9.e+-]+)")),
    "corridor.alpha": ("chapter4", rx(r"afterwards .*? max \|alpha\| ([0-9.e+-]+)")),
    "corridor.dv": ("chapter4", rx(r"max \|v\(t_k\+1\) - v\(t_k\)\| ([0-9.e+-]+)")),
    "corridor.err40": ("chapter4", rx(r"at t = 40 s: ([0-9.e+-]+)\.")),
    "corridor.err100": ("chapter4", rx(r"configuration error to p6 at t = 100 s: ([0-9.e+-]+),")),
    "rs.reversals": ("chapter4", rx(r"(\d+) speed reversals")),
    "rs.cusp1": ("chapter4", rx(r"closest approach to the cusps ([0-9.e+-]+), ([0-9.e+-]+)", 1)),
    "rs.cusp2": ("chapter4", rx(r"closest approach to the cusps ([0-9.e+-]+), ([0-9.e+-]+)", 2)),
    "rs.final": ("chapter4", rx(r"cusps [0-9.e+-]+, [0-9.e+-]+, final configuration error ([0-9.e+-]+)\.")),
    "wheels.a": ("chapter4", rx(r"\|a\| up to ([0-9.]+) > eps_1")),
    "wheels.dist": ("chapter4", rx(r"follows the corridor within ([0-9.e+-]+) of the nominal path")),
    "noise.dist": ("chapter4", rx(r"sigma = 0\.002 \(seed 4\): max distance to the nominal path ([0-9.e+-]+)")),
    # chapter 6
    "n4.norm": ("chapter6", rx(r"Euler dt = 0\.05: \|\|x\(60\)\|\| = ([0-9.e+-]+);")),
    "n4.ratio": ("chapter6", rx(r"\(ratio ([0-9.]+); Theorem 6\.2: 2\(n-2\) = 4\)")),
    "tmw.norm": ("chapter6", rx(r"Teel-Murray-Walsh from the same start: \|\|x\(60\)\|\| = ([0-9.e+-]+)")),
    "tmw.factor": ("chapter6", rx(r"\((\d+) x larger\)")),
    "n5.t_small": ("chapter6", rx(_N5 + r"\|\|z\|\| < 1e-6 from t = ([0-9.]+-[0-9.]+) s")),
    "n6.t_small": ("chapter6", rx(_N6 + r"\|\|z\|\| < 1e-6 from t = ([0-9.]+-[0-9.]+) s")),
    "n5.rate_z": ("chapter6", rx(_N5 + r"\|\|z\(t_i\)\|\|_1 ([0-9.]+) /s")),
    "n6.rate_z": ("chapter6", rx(_N6 + r"\|\|z\(t_i\)\|\|_1 ([0-9.]+) /s")),
    "n5.rate_x1": ("chapter6", rx(_N5 + r"\|x1\(t_i\)\| ([0-9.]+) /s")),
    "n6.rate_x1": ("chapter6", rx(_N6 + r"\|x1\(t_i\)\| ([0-9.]+) /s")),
    "n5.ratio": ("chapter6", rx(_N5 + r"\(ratio ([0-9.]+),")),
    "n6.ratio": ("chapter6", rx(_N6 + r"\(ratio ([0-9.]+),")),
    "n5.ratios": ("chapter6", rx(_N5 + r"per start ([0-9.]+-[0-9.]+);")),
    "n6.ratios": ("chapter6", rx(_N6 + r"per start ([0-9.]+-[0-9.]+);")),
    "park1.pos": ("chapter6", rx(r"1 trailer\(s\).*?position error ([0-9.e+-]+) m")),
    "park1.angle": ("chapter6", rx(r"1 trailer\(s\).*?max angle error ([0-9.e+-]+) rad")),
    "park1.margin": ("chapter6", rx(r"1 trailer\(s\).*?smallest domain margin ([0-9.]+)")),
    "park2.pos": ("chapter6", rx(r"2 trailer\(s\).*?position error ([0-9.e+-]+) m")),
    "park2.angle": ("chapter6", rx(r"2 trailer\(s\).*?max angle error ([0-9.e+-]+) rad")),
    "park2.margin": ("chapter6", rx(r"2 trailer\(s\).*?smallest domain margin ([0-9.]+)")),
    # posture benchmark, from (0, 1, 0) and over the suite
    "posture.circle.t": ("posture", cell(CIRCLE, PARALLEL, T_SETTLE)),
    "posture.circle.v": ("posture", cell(CIRCLE, PARALLEL, "peak abs(v)")),
    "posture.circle.cusps": ("posture", cell(CIRCLE, PARALLEL, "cusps")),
    "posture.circle.heading": ("posture", cell(CIRCLE, PARALLEL, HEADING)),
    "posture.fast.t": ("posture", cell(FAST, PARALLEL, T_SETTLE)),
    "posture.fast.v": ("posture", cell(FAST, PARALLEL, "peak abs(v)")),
    "posture.fast.cusps": ("posture", cell(FAST, PARALLEL, "cusps")),
    "posture.fast.heading": ("posture", cell(FAST, PARALLEL, HEADING)),
    "posture.polar.t": ("posture", cell(POLAR, PARALLEL, T_SETTLE)),
    "posture.polar.v": ("posture", cell(POLAR, PARALLEL, "peak abs(v)")),
    "posture.polar.cusps": ("posture", cell(POLAR, PARALLEL, "cusps")),
    "posture.polar.heading": ("posture", cell(POLAR, PARALLEL, HEADING)),
    "posture.pomet.t": ("posture", cell(POMET, PARALLEL, T_SETTLE)),
    "posture.pomet.v": ("posture", cell(POMET, PARALLEL, "peak abs(v)")),
    "posture.pomet.cusps": ("posture", cell(POMET, PARALLEL, "cusps")),
    "posture.pomet.heading": ("posture", cell(POMET, PARALLEL, HEADING)),
    "posture.pomet.rotation_t": ("posture", cell(POMET, ROTATION, T_SETTLE)),
    "posture.pomet.cusp_span": ("posture", span(POMET, "cusps", (ROTATION,))),
    "posture.pomet.heading_span": ("posture", span(POMET, HEADING, (ROTATION,))),
    "posture.slowdown": ("posture", ratio(cell(CIRCLE, PARALLEL, T_SETTLE), cell(POLAR, PARALLEL, T_SETTLE), ".1f")),
    "posture.speedup": ("posture", ratio(cell(POLAR, PARALLEL, T_SETTLE), cell(FAST, PARALLEL, T_SETTLE), ".2f")),
    "posture.fast.others": ("posture", span(FAST, T_SETTLE, (PARALLEL, ROTATION))),
    "posture.polar.others": ("posture", span(POLAR, T_SETTLE, (PARALLEL, ROTATION))),
    "posture.rotation_t": ("posture", cell(FAST, ROTATION, T_SETTLE)),
    "posture.polar.rotation_t": ("posture", cell(POLAR, ROTATION, T_SETTLE)),
    # terminal mode under noise (10,000 starts per row)
    **{f"terminal.{tag}.{key}": ("terminal", noise_cell(law, sigma, column, part))
       for tag, law, sigma in (("s002", "terminal 0.05 m", "0.002"), ("s01", "terminal 0.05 m", "0.01"),
                               ("s05", "terminal 0.05 m", "0.05"), ("printed", "as printed", "0.01"),
                               ("s05wide", "terminal 0.25 m", "0.05"))
       for key, column, part in _NOISE_COLUMNS if f"{tag}.{key}" in _QUOTED},
    # validate once, then run kernels (machine-dependent ratios)
    "kernels.trailer1": ("kernels-python", kernel_ratio("trailer", "1")),
    "kernels.trailer1000": ("kernels-python", kernel_ratio("trailer", "1000")),
    "kernels.pf1": ("kernels-python", kernel_ratio("path_follower", "1")),
    "kernels.pf1000": ("kernels-python", kernel_ratio("path_follower", "1000")),
    # cost of the python-control blocks (machine-dependent: refreshed with --timings, never compared)
    "blocks.ct_us": ("blocks", rx(r"\| control\.input_output_response, 1 run \| ([0-9.]+) \|")),
    "blocks.sim_us": ("blocks", rx(r"\| nonholo_ctrl\.simulate, 1 run \| ([0-9.]+) \|")),
    "blocks.sim_x": ("blocks", rx(r"\(([0-9.]+)x faster\)")),
    "blocks.batch_us": ("blocks", rx(r"\| nonholo_ctrl\.simulate, batch of \d+ \| ([0-9.]+) \(whole batch\)")),
    "blocks.batch_x": ("blocks", rx(r"\((\d+)x faster per run\)")),
}


def marks(text: str) -> list[re.Match]:
    """Every ``<!--v:KEY-->VALUE<!--/v-->`` of the README text."""
    return list(MARK.finditer(text))


def paragraph_around(text: str, pos: int) -> str:
    """The paragraph (between blank lines) holding ``pos``, with the paragraph before it."""
    start = text.rfind("\n\n", 0, pos)
    start = text.rfind("\n\n", 0, max(start, 0)) if start > 0 else 0
    end = text.find("\n\n", pos)
    return text[max(start, 0): end if end >= 0 else len(text)]


def compute(sources: list[str]) -> dict[str, str]:
    """Run ``sources`` once each and return {KEY: VALUE} for their facts."""
    values = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in sources:
            out = Path(tmp) / name
            out.mkdir()
            printed = SOURCES[name].produce(out)
            for key, (src, pick) in FACTS.items():
                if src == name:
                    values[key] = pick(printed)
    return values


def rewrite(text: str, values: dict[str, str]) -> tuple[str, list[str]]:
    """``text`` with every marked value in ``values`` replaced; also the list of 'key: old -> new' changes."""
    changes = []

    def sub(m: re.Match) -> str:
        key, old = m.group("key"), m.group("value")
        if key not in values:
            return m.group(0)
        if values[key] != old:
            changes.append(f"{key}: {old} -> {values[key]}")
        return f"<!--v:{key}-->{values[key]}<!--/v-->"

    return MARK.sub(sub, text), changes


def main(argv: list[str] | None = None) -> int:
    """Recompute the README's measured numbers; rewrite README.md (or only report with --check)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="*", help=f"sources to rerun, of {list(SOURCES)} (default: all)")
    parser.add_argument("--check", action="store_true", help="report differences, do not write")
    parser.add_argument("--timings", action="store_true", help="also refresh machine-dependent timings")
    args = parser.parse_args(argv)
    unknown = [n for n in args.sources if n not in SOURCES]
    if unknown:
        parser.error(f"unknown sources {unknown}; known: {list(SOURCES)}")
    names = args.sources or [n for n, s in SOURCES.items() if args.timings or not s.timing]
    text = README.read_text()
    new, changes = rewrite(text, compute(names))
    print("\n".join(changes) if changes else "README numbers up to date")
    if not args.check and changes:
        README.write_text(new)
    return 1 if args.check and changes else 0


if __name__ == "__main__":
    sys.exit(main())
