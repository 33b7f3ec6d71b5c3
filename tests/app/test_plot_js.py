"""The ticks of the app's canvas plotter (``plot.js``), run in Node.js: round steps that cover
the range, and labels that read back as the tick values."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import pytest

import thrombosim.app

PLOT_JS = Path(thrombosim.app.__file__).with_name("plot.js")
RANGES = [(0.0, 5.0, 4), (0.0, 2.6, 4), (0.0, 40.86, 5), (0.0, 0.0031, 4), (-3.0, 7.0, 5),
          (0.0, 1e6, 4), (2.0, 2.0, 3), (0.123, 0.1234, 5), (-250.0, -3.0, 6), (0.0, 1.0, 2)]


def run_ticks() -> list[dict]:
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        pytest.skip("no Node.js on PATH (Debian: apt-get install nodejs)")
    script = (f"const m = await import({json.dumps(PLOT_JS.as_uri())});\n"
              f"const out = {json.dumps(RANGES)}.map(([lo, hi, n]) => {{\n"
              "  const t = m.ticks(lo, hi, n);\n"
              "  return {step: t.step, values: t.values,\n"
              "          labels: t.values.map((v) => m.label(v, t.step))};\n"
              "});\nconsole.log(JSON.stringify(out));\n")
    done = subprocess.run([node, "--input-type=module", "-e", script], capture_output=True,
                          text=True, timeout=60, check=True)
    return json.loads(done.stdout)


def test_ticks_are_round_steps_that_cover_the_range():
    for (lo, hi, n), t in zip(RANGES, run_ticks(), strict=True):
        step, values = t["step"], t["values"]
        if hi <= lo:  # a constant: the plotter widens it
            hi = lo + (abs(lo) or 1.0)
        mantissa = step / 10 ** math.floor(math.log10(step) + 1e-12)
        assert any(math.isclose(mantissa, m, rel_tol=1e-9) for m in (1, 2, 2.5, 5, 10)), t
        assert step >= (hi - lo) / n * (1 - 1e-9)  # no more ticks than asked for, about
        assert values[0] <= lo + 1e-12 * abs(lo) and values[-1] >= hi - 1e-12 * abs(hi), t
        assert len(values) <= n + 3
        for a, b in zip(values, values[1:], strict=False):
            assert math.isclose(b - a, step, rel_tol=1e-9), t
        for v, text in zip(values, t["labels"], strict=True):
            assert abs(float(text) - v) <= 0.05 * step, (text, v)
            if abs(v) < 1e5 and not (v and abs(v) < 1e-4):
                assert "e" not in text
