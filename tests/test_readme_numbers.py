"""Issue 9 item 8: the README's measured numbers equal what the commands named next to them print.

The numbers are marked in README.md and recomputed by ``tests/readme_numbers.py`` (``bash run.sh readme`` rewrites
them). The demo's chapter 6 is checked in the default run (about 15 s); chapter 4 and the posture benchmark take
about 40 s each and are checked by ``bash run.sh slow``; timings are never compared.
"""

from __future__ import annotations

import pytest
import readme_numbers as rn

TEXT = rn.README.read_text()
MARKS = rn.marks(TEXT)
COMPARED = [n for n, s in rn.SOURCES.items() if not s.timing]


def test_every_mark_is_a_known_fact_named_next_to_its_command():
    assert len(MARKS) >= 50
    unknown = [m.group("key") for m in MARKS if m.group("key") not in rn.FACTS]
    assert not unknown
    unnamed = [m.group("key") for m in MARKS
               if f"`{rn.SOURCES[rn.FACTS[m.group('key')][0]].command}" not in rn.paragraph_around(TEXT, m.start())]
    assert not unnamed, f"the command is not named next to {unnamed}"
    unused = set(rn.FACTS) - {m.group("key") for m in MARKS}
    assert not unused, f"facts never quoted in the README: {unused}"


def test_rewrite_replaces_only_marked_values():
    text = "a <!--v:x-->1.0<!--/v--> b <!--v:y-->2<!--/v--> 1.0"
    new, changes = rn.rewrite(text, {"x": "1.5"})
    assert new == "a <!--v:x-->1.5<!--/v--> b <!--v:y-->2<!--/v--> 1.0"
    assert changes == ["x: 1.0 -> 1.5"]
    assert rn.rewrite(new, {"x": "1.5"})[1] == []


def test_extractors_fail_loudly():
    with pytest.raises(LookupError):
        rn.rx(r"ratio ([0-9.]+)")("ratio 1.0, ratio 2.0")
    table = "| law | start | cusps |\n|---|---|---|\n| A | s1 | 3 |\n| A | s2 | 15 |\n| B | s1 | 0 |\n"
    assert rn.span("A", "cusps")(table) == "3–15"
    assert rn.cell("B", "s1", "cusps")(table) == "0"
    with pytest.raises(LookupError):
        rn.cell("C", "s1", "cusps")(table)


def _compare(source: str) -> None:
    values = rn.compute([source])
    mismatched = [f"{m.group('key')}: README {m.group('value')!r}, `{rn.SOURCES[source].command}` prints "
                  f"{values[m.group('key')]!r}" for m in MARKS if rn.FACTS[m.group("key")][0] == source
                  and values[m.group("key")] != m.group("value")]
    assert not mismatched, "run `bash run.sh readme` and review the diff:\n" + "\n".join(mismatched)


@pytest.mark.parametrize("source", [n for n in COMPARED if not rn.SOURCES[n].slow])
def test_readme_numbers_match(source):
    _compare(source)


@pytest.mark.slow
@pytest.mark.parametrize("source", [n for n in COMPARED if rn.SOURCES[n].slow])
def test_readme_numbers_match_slow(source):
    _compare(source)
