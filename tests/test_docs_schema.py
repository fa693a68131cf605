"""docs/case_files.md carries the key tables rendered from railcore.case_file.SCHEMA and
VEHICLE_KEYS: a key added, removed or re-documented in the reader must show in the docs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_case_file_docs_are_the_schema():
    run = subprocess.run([sys.executable, str(DOCS / "make_case_schema.py"), "--check"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, (run.stdout + run.stderr)[-2000:]


def test_the_check_sees_a_stale_table(tmp_path, monkeypatch):
    """The --check compares the text between the markers: a table edited by hand is out of date."""
    sys.path.insert(0, str(DOCS))
    try:
        import make_case_schema as mcs
    finally:
        sys.path.remove(str(DOCS))
    stale = tmp_path / "case_files.md"
    text = mcs.DOC.read_text()
    begin = text.index(mcs.BEGIN) + len(mcs.BEGIN)
    stale.write_text(text[:begin] + "\n| a hand-edited row |" + text[begin:])
    monkeypatch.setattr(mcs, "DOC", stale)
    assert mcs.main(["--check"]) != 0
