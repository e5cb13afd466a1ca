"""Every complete Python snippet of the README (a ```python block) runs as written: a user copies them.

Fragments that need files or a cluster the reader has (```py blocks) are not run here; their calls are tested in
the test files of their parts.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
SNIPPETS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_readme_snippet_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(SNIPPETS[index], f"README.md snippet {index + 1}", "exec"), {"__name__": "readme_snippet"})


def test_there_are_snippets():
    assert len(SNIPPETS) >= 4
