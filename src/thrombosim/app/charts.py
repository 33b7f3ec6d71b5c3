"""The app's charts as plain Vega-Lite specifications with their tables.

A spec depends only on the shape of what is drawn (how many slices), never on the values:
those are all in its tables, each a named dataset of a fixed name (one per layer, so that no
layer filters rows). So when an input changes, the page sends the same spec with new tables
and the browser swaps the data of the chart it already has, instead of building a new one
(which takes far longer). The browser evaluates Vega expressions with an interpreter, so
the specs avoid expressions per row: no filter transforms, no checks for invalid values
beyond the two per point Vega-Lite always adds (the tables hold finite numbers only), no
parsing of the tables' columns (they arrive as numbers) and no accessibility description per
point (a canvas drawing has no elements to describe). Every table comes from the functions of
:mod:`thrombosim.app.logic`, i.e. from the runs of :func:`thrombosim.simulate`; nothing
is computed here.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from thrombosim.app import logic as L

Spec = dict[str, Any]
#: the height of the result charts [px]
HEIGHT = 260
#: above this many slices the slices are coloured along a scale, not one colour each [-]
MANY_SLICES = 10
#: no per-row checks of invalid values (every table is finite) and no per-row ARIA
#: description: Vega-Lite otherwise formats every point of every line into a text (with the
#: parsing below, about half of the browser's work redrawing a chart), for elements a canvas
#: drawing does not have
CONFIG = {"mark": {"invalid": "show"}, "aria": False}
#: the format of every table: no parsing (each column arrives typed, from Arrow); without
#: it Vega-Lite converts the x column of a line to numbers again, row by row
TABLE_FORMAT = {"parse": None}


#: drawn on a canvas: a new table redraws it at once, where an SVG drawing would be
#: updated element by element
EMBED = {"embedOptions": {"renderer": "canvas"}}


def chart(layers: list[Spec], tables: dict[str, Any], **props: Any) -> Spec:
    """A layered spec whose layers read the named ``tables`` (``{"data": {"name": ...}}``),
    each without parsing (:data:`TABLE_FORMAT`)."""
    layers = [{**layer, "data": {**layer["data"], "format": TABLE_FORMAT}} for layer in layers]
    return {**props, "config": CONFIG, "usermeta": EMBED, "layer": layers, "datasets": tables}


def _run_dash(runs: Sequence[tuple[Any, str]]) -> dict[str, Any]:
    """The encoding that tells the runs apart (dashed lines): only with a pinned run, as
    each channel costs the browser work per point."""
    if len(runs) < 2:
        return {}
    return {"strokeDash": {"field": "run", "type": "nominal",
                           "legend": {"orient": "bottom", "title": None}}}


def _runs_table(frames: list[Any], runs: Sequence[tuple[Any, str]]):
    """The frames of the runs as one table; its ``run`` column only with a pinned run (the
    browser converts every cell of a table to a row of its own)."""
    import pandas as pd

    df = pd.concat(frames, ignore_index=True)
    return df if len(runs) > 1 else df.drop(columns="run")


def slice_chart(runs: Sequence[tuple[Any, str]], variable: str, unit: str, title: str,
                limit: float | None = None) -> Spec:
    """A per-slice variable over time, one line per slice and run.

    Parameters
    ----------
    runs : sequence of (SimulationResult, str)
        The runs drawn and their names (the first is the current one).
    variable : str
        A per-slice field of the runs (``"displacement"``).
    unit : str
        The unit it is drawn in (``"mm"``).
    title : str
        The chart and axis title.
    limit : float, optional
        A value drawn as a dashed red rule [``unit``], when it is no more than twice the
        largest value drawn.

    Returns
    -------
    dict
        The Vega-Lite spec with its tables: ``lines`` (``time_s, slice, value`` and, with
        a pinned run, ``run``, from :func:`~thrombosim.app.logic.slice_frame`) and
        ``limit`` (``value``: no row or one).
    """
    import pandas as pd

    df = _runs_table([L.slice_frame(r, variable, unit, name) for r, name in runs], runs)
    n_slices = int(df["slice"].max())
    shown = limit is not None and limit <= 2.0 * max(float(df["value"].max()), 1e-12)
    rule = pd.DataFrame({"value": [float(limit)] if shown else []}, dtype=float)
    # one line per slice: a nominal colour groups by itself, a colour scale needs a detail
    by_slice = {"color": {"field": "slice", "type": "quantitative",
                          "scale": {"scheme": "viridis"}},
                "detail": {"field": "slice", "type": "nominal"}} \
        if n_slices > MANY_SLICES else {"color": {"field": "slice", "type": "nominal"}}
    lines = {"data": {"name": "lines"}, "mark": {"type": "line", "strokeWidth": 1.2},
             "encoding": {"x": {"field": "time_s", "type": "quantitative",
                                "title": "time [s]"},
                          "y": {"field": "value", "type": "quantitative", "title": title},
                          **by_slice, **_run_dash(runs)}}
    rules = {"data": {"name": "limit"},
             "mark": {"type": "rule", "color": "red", "strokeDash": [4, 3]},
             "encoding": {"y": {"field": "value", "type": "quantitative"}}}
    return chart([lines, rules], {"lines": df, "limit": rule}, title=title, height=HEIGHT)


def stress_elongation_chart(runs: Sequence[tuple[Any, str]]) -> Spec:
    """The largest von Mises stress over the slices against the clot elongation (table
    ``curve``: :func:`~thrombosim.app.logic.stress_elongation_frame`)."""
    df = _runs_table([L.stress_elongation_frame(r, name) for r, name in runs], runs)
    layer = {"data": {"name": "curve"}, "mark": "line",
             "encoding": {"x": {"field": "elongation_mm", "type": "quantitative",
                                "title": "clot elongation [mm]"},
                          "y": {"field": "von_mises_kPa", "type": "quantitative",
                                "title": "max von Mises stress [kPa]"},
                          **_run_dash(runs)}}
    return chart([layer], {"curve": df}, title="stress vs elongation", height=HEIGHT)


def mohr_chart(runs: Sequence[tuple[Any, str]]) -> Spec:
    """Mohr's circle of the worst slice and instant of each run, with its stress points.

    Tables: ``circle`` (``sigma, tau, order, run``: :func:`~thrombosim.app.logic.circle_frame`)
    and ``points`` (``x, y, 1, 2`` of :func:`~thrombosim.app.logic.mohr_circle`).
    """
    import pandas as pd

    circles, points = [], []
    for r, name in runs:
        m = L.mohr_circle(r)
        circles.append(L.circle_frame(m).assign(run=name))
        points.append(pd.DataFrame({
            "sigma": [m["sigma_x"], m["sigma_y"], m["sigma_1"], m["sigma_2"]],
            "tau": [m["tau_xy"], -m["tau_xy"], 0.0, 0.0], "point": ["x", "y", "1", "2"],
            "run": name}))
    x = {"field": "sigma", "type": "quantitative", "title": "normal stress [kPa]"}
    y = {"field": "tau", "type": "quantitative", "title": "shear stress [kPa]"}
    circle = {"data": {"name": "circle"}, "mark": "line",
              "encoding": {"x": x, "y": y, "order": {"field": "order", "type": "quantitative"},
                           **_run_dash(runs)}}
    dots = {"data": {"name": "points"}, "mark": {"type": "point", "filled": True},
            "encoding": {"x": {"field": "sigma", "type": "quantitative"},
                         "y": {"field": "tau", "type": "quantitative"},
                         "tooltip": [{"field": "point", "type": "nominal"},
                                     {"field": "sigma", "type": "quantitative"},
                                     {"field": "tau", "type": "quantitative"}]}}
    return chart([circle, dots], {"circle": _runs_table(circles, runs),
                                  "points": pd.concat(points, ignore_index=True)},
                 title="Mohr's circle", height=HEIGHT)


def mohr_caption(result) -> str:
    """The slice, instant and stress of the drawn Mohr circle (the chart's legend text)."""
    m = L.mohr_circle(result)
    return (f"Mohr's circle of slice {m['slice']} at t = {m['time_s']:.4g} s "
            f"(von Mises {m['von_mises']:.4g} kPa), the largest stress of the run")


def clot_chart(result, i_t: int) -> Spec:
    """The slices of the clot at instant ``i_t``, each coloured by its von Mises stress.

    Tables: ``slices`` (:func:`~thrombosim.app.logic.clot_frame`) and ``range``, two
    invisible points at 0 and at the largest stress of the whole run: the colour scale
    spans both, so that instants compare.
    """
    import pandas as pd

    clot = L.clot_frame(result, i_t)
    vmax = float(np.max(result.fields["von_mises_stress"])) / 1e3 or 1.0
    ends = pd.DataFrame({"x": [0.0, 0.0], "y": [0.0, 0.0], "von_mises_kPa": [0.0, vmax]})
    color = {"field": "von_mises_kPa", "type": "quantitative", "title": "von Mises [kPa]",
             "scale": {"scheme": "inferno"}}
    rects = {"data": {"name": "slices"},
             "mark": {"type": "rect", "stroke": "black", "strokeWidth": 0.5},
             "encoding": {
                 "x": {"field": "x0", "type": "quantitative",
                       "title": "position [mm] (catheter tip at 0, proximal face left)"},
                 "x2": {"field": "x1"},
                 "y": {"field": "lo", "type": "quantitative", "title": "radius [mm]"},
                 "y2": {"field": "h"}, "color": color,
                 "tooltip": [{"field": "slice", "type": "quantitative"},
                             {"field": "von_mises_kPa", "type": "quantitative"}]}}
    scale_ends = {"data": {"name": "range"}, "mark": {"type": "point", "opacity": 0},
                  "encoding": {"x": {"field": "x", "type": "quantitative"},
                               "y": {"field": "y", "type": "quantitative"},
                               "color": color}}
    tip = {"data": {"name": "range"}, "mark": {"type": "rule", "color": "gray"},
           "encoding": {"x": {"datum": 0.0}}}
    return chart([rects, scale_ends, tip], {"slices": clot, "range": ends},
                 title="clot at the chosen instant", height=170)


def material_chart(case) -> Spec:
    """The stress-strain curve of each material of a case (table ``curves``:
    :func:`~thrombosim.app.logic.material_curves`)."""
    layer = {"data": {"name": "curves"}, "mark": "line",
             "encoding": {"x": {"field": "strain", "type": "quantitative",
                                "title": "engineering strain [-]"},
                          "y": {"field": "stress_kPa", "type": "quantitative",
                                "title": "stress [kPa]"},
                          "color": {"field": "material", "type": "nominal"}}}
    return chart([layer], {"curves": L.material_curves(case)}, height=160)


def runs_of(case_toml: str, pinned_toml: str | None = None) -> list[tuple[Any, str]]:
    """The current run and the pinned one (if any) with their names, from their resolved
    cases (runs cached by :func:`~thrombosim.app.logic.simulate_toml`)."""
    runs = [(L.simulate_toml(case_toml), "current")]
    if pinned_toml:
        pinned = L.simulate_toml(pinned_toml)
        runs.append((pinned, f"pinned: {pinned.case.name}"))
    return runs


@lru_cache(maxsize=L.CACHE_RUNS)
def result_charts(case_toml: str, pinned_toml: str | None = None
                  ) -> tuple[Spec, Spec, Spec]:
    """The charts always shown, cached by the resolved cases: displacement, von Mises
    stress (with the limit of the current run) and stress against elongation.

    The page passes each to Streamlit, which copies a spec before changing it.
    """
    runs = runs_of(case_toml, pinned_toml)
    limit = runs[0][0].summary["stress_limit_kPa"]
    return (slice_chart(runs, "displacement", "mm", "displacement [mm]"),
            slice_chart(runs, "von_mises_stress", "kPa", "von Mises stress [kPa]", limit),
            stress_elongation_chart(runs))
