"""Every Python block of README.md and docs/ runs as written, from the repository's root."""

import re

import pytest
from conftest import ROOT

BLOCKS = [
    pytest.param(code, id=f"{path.name}:{n}")
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for n, code in enumerate(re.findall(r"```python\n(.*?)```", path.read_text(), re.S))
]


@pytest.mark.parametrize("code", BLOCKS)
def test_python_block_runs(code, monkeypatch):
    monkeypatch.chdir(ROOT)
    exec(compile(code, "<doc block>", "exec"), {"__name__": "__doc_block__"})


def test_the_docs_have_python_blocks():
    assert len(BLOCKS) >= 2
