"""Where the experiments write: a results folder, JSON files and the paths they report."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def results_folder(path: Path | str) -> Path:
    """The results folder, created if missing."""
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` as compact JSON (refusing NaN and infinities); returns the path."""
    path.write_text(json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n")
    return path


def rounded(value: float, digits: int = 4) -> float:
    """A table figure: ``value`` rounded to ``digits`` decimals, with −0.0 shown as 0.0."""
    if not math.isfinite(value):
        raise ValueError(f"not a finite figure: {value!r}")
    return round(value, digits) + 0.0
