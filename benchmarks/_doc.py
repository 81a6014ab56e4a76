"""Sections of docs/benchmarks.md that benchmark scripts write between ``<!-- NAME: … -->`` and
``<!-- /NAME -->`` (benchmarks/run.py keeps them when it rewrites the rest)."""
from __future__ import annotations

from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"


def write_section(begin: str, end: str, lines: list[str], doc: Path = DOC) -> None:
    """Replace the section that starts with the line ``begin`` and ends with ``end`` (or append it).
    ``lines`` are the section's lines, ``begin`` and ``end`` included."""
    text = doc.read_text(encoding="utf-8") if doc.exists() else "# Benchmarks\n"
    block = "\n".join(lines)
    if begin in text and end in text:
        head, _, rest = text.partition(begin)
        _, _, tail = rest.partition(end)
        text = head + block + tail
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    doc.write_text(text, encoding="utf-8")
