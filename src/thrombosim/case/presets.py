"""The built-in cases: TOML files shipped in ``thrombosim/case/presets``.

Listing them reads only the files (no unit registry, no numerics), so that
``thrombosim presets`` answers at once.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

PRESET_DIR = Path(__file__).parent / "presets"


def preset_names() -> list[str]:
    """Names of the built-in presets (files in ``thrombosim/case/presets``)."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


def preset_summary(name: str) -> str:
    """First line of a preset's description."""
    with open(PRESET_DIR / f"{name}.toml", "rb") as fh:
        data = tomllib.load(fh)
    return str(data.get("case", {}).get("description", "")).strip().splitlines()[0]
