"""The product speaks of itself only: no internal notes, tracker numbers or machine paths.

Every shipped or published text is scanned: the package (code, presets, data), the docs,
the README, CHANGELOG, CONTRIBUTING, the examples, benchmarks and tests. The patterns are
written so that this file does not itself hold the words it looks for (it is skipped).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PATTERNS = (
    r"(?-i:\b(?!README|CHANGELOG|CONTRIBUTING)[A-Z]{5,}\.md\b)",  # internal notes files
    r"\bissue\s+#?\d", r"\(\s*issue\s",                     # tracker numbers
    r"\bseed\s+paper\b", r"\bthe\s+seed\b",                 # how the paper reached us
    r"\bthe\s+lead\b(?!\s+angle)",                           # the development roles
    r"\.\./shared", r"/w[o]rk/", r"/h[o]me/\w", r"/r[o]ot/",  # the development machine
)
SUFFIXES = {".py", ".md", ".rst", ".toml", ".json", ".csv", ".txt", ".cfg", ".yml", ".yaml"}


def _texts():
    tops = [ROOT / "src", ROOT / "docs", ROOT / "examples", ROOT / "benchmarks",
            ROOT / "tests"]
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "CONTRIBUTING.md",
             ROOT / "pyproject.toml"]
    for top in tops:
        files += [p for p in top.rglob("*") if p.is_file() and p.suffix in SUFFIXES
                  and "_build" not in p.parts and "__pycache__" not in p.parts]
    me = Path(__file__).resolve()
    return [f for f in files if f.resolve() != me]


def test_no_internal_reference_anywhere():
    hits = []
    for path in _texts():
        text = path.read_text(errors="replace")
        for pattern in PATTERNS:
            for m in re.finditer(pattern, text, re.IGNORECASE):
                line = text.count("\n", 0, m.start()) + 1
                hits.append(f"{path.relative_to(ROOT)}:{line}: {m.group(0)!r}")
    assert len(_texts()) > 100
    assert hits == []
