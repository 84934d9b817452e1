"""The selection map's section of stepping.md and its figure."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from biped_balance.model.params import PRESETS
from biped_balance.reports.stepping_map import COLORS, map_section, plot_selection_map
from biped_balance.studies.stepping.selection import STRATEGY_CLASSES, InPlaceLimits, selection_map

NAO = PRESETS["nao"]
HEIGHTS = (0.15, 0.33, 0.45)


def _maps():
    maps = []
    for d in (1, -1):
        ip = InPlaceLimits(heights=HEIGHTS, ankle=(1.0, 0.5, 0.4), ankle_hip=(1.5, 0.9, 0.8), direction=d, source="S")
        maps.append(selection_map(NAO, ip, np.linspace(0, 3, 31)))
    return maps, ip


def test_section_has_a_row_per_height_and_direction() -> None:
    maps, ip = _maps()
    lines = map_section(maps, [ip])
    assert "In place: S." in " ".join(lines)
    rows = [line for line in lines if line.startswith(("| forward", "| backward"))]
    assert len(rows) == 2 * len(HEIGHTS)
    cells = rows[-1].strip("| ").split(" | ")
    assert cells[:2] == ["backward", "0.450"]
    assert [float(c) for c in cells[2:]] == [round(v, 3) for v in maps[1].thresholds[-1]]


def test_figure_fills_every_region_on_the_given_axes() -> None:
    maps, _ = _maps()
    fig = Figure()
    ax = fig.subplots()
    assert plot_selection_map(maps, trunk_height=0.33, ax=ax) is fig
    assert len(COLORS) == len(STRATEGY_CLASSES)
    assert len(ax.collections) == len(COLORS) * len(maps)  # one filled region per class and direction
    reach = 1.1 * max(float(m.thresholds.max()) for m in maps)
    np.testing.assert_allclose(ax.get_xlim(), (-reach, reach), rtol=1e-12)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == list(STRATEGY_CLASSES)
