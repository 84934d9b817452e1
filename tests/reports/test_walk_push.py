"""``walk_pushes.md`` / ``.json`` from a hand-made result (no MuJoCo)."""

from __future__ import annotations

import json

from biped_balance.reports.walk_push import render, write
from biped_balance.studies.walk.push import PushLimit, WalkPushResult, WalkPushSpec

SPEC = WalkPushSpec(directions=("forward", "outward"), phases=(0.2, 0.7))
LIMITS = (
    PushLimit("forward", 0.2, 0.4, 0.425, True, 7, 3.1),
    PushLimit("forward", 0.7, 0.3, 0.325, True, 7, 3.2),
    PushLimit("outward", 0.2, 1.6, None, False, 1, None),
    PushLimit("outward", 0.7, 0.5, 0.525, True, 7, 3.3),
)
RESULT = WalkPushResult(spec=SPEC, limits=LIMITS, mass=5.3, unpushed_fell=False, walks=23, elapsed_s=12.0)


def test_render_gives_the_per_phase_table_and_the_worst_phase_against_atlas():
    text = render(RESULT)
    assert "| forward | 0.400 | 0.300 |" in text
    assert "| outward | ≥ 1.600 | 0.500 |" in text  # not bracketed: at least dv_max
    # forward's worst phase 0.3 m/s: 0.3 / sqrt(9.81 * 0.26) = 0.188 against Atlas's 0.8 / sqrt(9.81 * 1.09) = 0.245
    assert "| forward | 0.300 | 0.188 | 0.8 | 0.245 | 0.77 |" in text
    assert "| outward | 0.500 | 0.313 | 0.5-0.6 | 0.153-0.183 | 1.71-2.05 |" in text
    assert "unpushed walk fell" not in text


def test_write_gives_json_and_markdown(tmp_path):
    paths = write(RESULT, tmp_path / "out")
    assert sorted(p.name for p in paths) == ["walk_pushes.json", "walk_pushes.md"]
    data = json.loads((tmp_path / "out" / "walk_pushes.json").read_text())
    assert data["limits"][2]["fell"] is None and data["limits"][2]["bracketed"] is False
    assert data["comparison"][1]["robot_phase"] == 0.7


def test_render_gives_the_lip_ceiling_beside_each_table():
    text = render(RESULT)
    c = RESULT.ceilings()
    assert f"| forward | 0.400 | 0.300 | {c[0].dv:.3f} / {c[1].dv:.3f} |" in text
    row = RESULT.comparison()[0]
    assert f"| 0.77 | {row['ceiling_dv']:.3f} | {row['ceiling_normalised']:.3f} | yes |" in text
    assert "LIP ceiling" in text
