"""Example: the Python API. Load a preset, change it, run it, read the results.

Run: python examples/python_api.py [output folder]
"""

import sys

import thrombosim
from thrombosim.output.files import write_results

case = thrombosim.load_case("mca-pump-068", {"suction.pressure": "-60 kPa", "clot.slices": 30})
result = thrombosim.simulate(case)
ds = result.dataset  # xarray.Dataset, dims time x slice, SI units in attrs
peak = ds["von_mises_stress"].max("slice")
print(f"{case.name}: extracted = {result.summary['extracted']}, "
      f"max von Mises {float(peak.max()) / 1e3:.3g} kPa, "
      f"max elongation {result.summary['max_elongation_mm']:.3g} mm")

# a small sweep through the same entry point
for kpa in (20, 40, 60, 80):
    r = thrombosim.simulate(thrombosim.with_overrides(case, {"suction.pressure": f"{kpa} kPa"}))
    print(f"  {kpa:3d} kPa: extracted {r.summary['extracted']!s:5}  "
          f"slip onset force {r.summary['slip_onset_force_N']}")

if len(sys.argv) > 1:
    write_results(result, sys.argv[1])
