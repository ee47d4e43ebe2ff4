"""Writing a benchmark's result: ``<stem>.json`` (the whole record) and ``<stem>.md`` (the
markdown lines the README and docs/ quote) in one folder, and the markdown printed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_report(out_dir: str | Path, stem: str, record: Any, lines: list[str], echo: bool = True) -> None:
    """Write ``out_dir/<stem>.json`` (``record``, indented, non-JSON values as strings) and
    ``out_dir/<stem>.md`` (``lines``), creating the folder, then print the lines (unless ``echo``
    is False: a script that printed them already)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.json").write_text(json.dumps(record, indent=1, default=str) + "\n")
    (out / f"{stem}.md").write_text("\n".join(lines) + "\n")
    if echo:
        print("\n".join(lines))
