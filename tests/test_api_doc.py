"""docs/api.md's example runs as written, from a temporary folder."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

API_DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def test_the_library_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    blocks = re.findall(r"```python\n(.*?)```", API_DOC.read_text(encoding="utf-8"), re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], str(API_DOC), "exec"), {"__name__": "api_example"})
    printed = capsys.readouterr().out
    assert "isam2:" in printed and "verdict ok" in printed
    assert re.search(r"horizontal RMS \d+\.\d\d m", printed)
    assert (tmp_path / "report" / "report.html").is_file()
