"""Pushes while walking (IHMC's quick protocol): a small case bisected end to end, the spec's refusals."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("mujoco")

from biped_balance.model.params import ParameterError
from biped_balance.mujoco.walk import WalkPush, WalkSpec, run_walk
from biped_balance.studies.polar.study import ATLAS_ANCHORS
from biped_balance.studies.walk.push import PushLimit, WalkPushResult, WalkPushSpec, bisections, run

# Two steps, the first pushed forward at 45 % of its single support; a coarse bisection on [0, 1.6] m/s.
SMALL = WalkPushSpec(
    walk=WalkSpec(steps=2), step=1, directions=("forward", "outward"), phases=(0.45,), dv_max=1.6, tolerance=0.4
)


@pytest.fixture(scope="module")
def small() -> WalkPushResult:
    return run(SMALL, progress=False)


def test_the_limit_is_bracketed_between_a_recovered_push_and_a_fall(small):
    assert not small.unpushed_fell  # a push of 0 recovers
    assert [(lim.direction, lim.phase) for lim in small.limits] == [("forward", 0.45), ("outward", 0.45)]
    for lim in small.limits:
        assert lim.bracketed and lim.fell is not None and lim.fall_time is not None
        assert 0.0 <= lim.recovered < lim.fell <= SMALL.dv_max  # dv_max fells the robot
        assert lim.fell - lim.recovered <= SMALL.tolerance
        assert lim.trials == 1 + math.ceil(math.log2(SMALL.dv_max / SMALL.tolerance))
    assert small.walks == 1 + sum(lim.trials for lim in small.limits)
    assert 5.0 < small.mass < 5.6


def test_the_bracket_is_what_the_walks_say(small):
    lim = small.limits[0]
    below = run_walk(SMALL.walk, push=SMALL.push("forward", 0.45, lim.recovered))
    above = run_walk(SMALL.walk, push=SMALL.push("forward", 0.45, lim.fell))
    assert not below.fell and above.fell
    assert above.fall_time == pytest.approx(lim.fall_time)


def test_normalised_figures_and_the_comparison_with_atlas(small):
    h = SMALL.walk.com_height
    assert small.normalised(1.0) == pytest.approx(1.0 / math.sqrt(9.81 * h))
    rows = small.comparison()
    assert [r["direction"] for r in rows] == ["forward", "outward"]
    atlas = {a.direction: a for a in ATLAS_ANCHORS}
    for row in rows:
        worst = small.worst(row["direction"])
        assert row["robot_dv"] == worst.recovered
        assert row["robot_normalised"] == pytest.approx(worst.recovered / math.sqrt(9.81 * h))
        low, high = atlas[row["direction"]].normalised()
        assert row["atlas_normalised"] == [low, high]
        assert row["ratio"] == pytest.approx([row["robot_normalised"] / high, row["robot_normalised"] / low])
    data = small.as_dict()
    assert data["spec"]["walk"]["steps"] == 2 and len(data["limits"]) == 2
    assert data["elapsed_s"] > 0 and data["timing"].startswith("fixed")


def test_the_worst_phase_is_the_smallest_limit():
    limits = (
        PushLimit("forward", 0.2, 0.3, 0.35, True, 5, 2.0),
        PushLimit("forward", 0.45, 0.1, 0.15, True, 5, 2.0),
        PushLimit("forward", 0.7, 0.5, None, False, 1, None),
    )
    spec = WalkPushSpec(directions=("forward",))
    result = WalkPushResult(spec=spec, limits=limits, mass=5.3, unpushed_fell=False, walks=12, elapsed_s=1.0)
    assert result.worst("forward").phase == 0.45


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"step": 11}, r"^step must be an integer within \[1, 10\]"),
        ({"step": 0}, r"^step must be"),
        ({"directions": ("up",)}, r"^directions must be"),
        ({"directions": ("forward", "forward")}, r"^directions must be"),
        ({"directions": ()}, r"^directions must be"),
        ({"phases": (0.2, 1.2)}, r"^phase must be"),
        ({"phases": ()}, r"^phases must be"),
        ({"dv_max": 0.0}, r"^dv_max must be"),
        ({"dv_max": 20.0}, r"^dv_max must be"),
        ({"dv_max": math.nan}, r"^dv_max must be"),
        ({"tolerance": 0.0}, r"^tolerance must be"),
        ({"tolerance": 5.0}, r"^tolerance must be"),
        ({"duration": 0.0}, r"^duration must be"),
    ],
)
def test_bad_spec_values_are_named(kwargs, needle):
    with pytest.raises(ParameterError, match=needle):
        WalkPushSpec(**kwargs)


def test_the_defaults_bisect_six_times_to_the_tolerance():
    spec = WalkPushSpec()
    assert spec.dv_max / 2 ** bisections(spec) <= spec.tolerance * (1 + 1e-9)
    assert bisections(spec) == 6  # 1.6 m/s / 2^6 = 0.025 m/s, the tolerance: not one more
    assert bisections(SMALL) == 2


def test_a_push_of_the_spec_is_its_step_and_duration():
    assert SMALL.push("inward", 0.2, 0.3) == WalkPush(direction="inward", phase=0.2, dv=0.3, duration=0.05, step=1)


def test_the_long_protocol_pushes_for_0_8_of_the_swing_from_10_percent_of_it():
    from biped_balance.studies.walk.push import ATLAS_LONG, protocol_spec

    spec = protocol_spec("long", WalkSpec(step_time=0.6, double_support=0.1), adaptation="location")
    assert spec.phases == (0.1,) and spec.duration == pytest.approx(0.8 * 0.5)
    assert spec.protocol == "long" and spec.adaptation == "location"
    assert ATLAS_LONG == {"forward": 1.2, "backward": 1.3, "inward": 0.45, "outward": 0.35}
    quick = protocol_spec("quick", WalkSpec())
    assert quick.phases == (0.2, 0.45, 0.7) and quick.duration == 0.05 and quick.adaptation == "none"


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"protocol": "medium"}, "protocol must be one of quick, long"),
        ({"adaptation": "timing"}, r"adaptation must be one of none, location, location\+timing"),
    ],
)
def test_bad_protocol_or_adaptation_is_named(kwargs, needle):
    with pytest.raises(ParameterError, match=needle):
        WalkPushSpec(**kwargs)


def test_a_long_push_longer_than_half_a_second_is_refused():
    from biped_balance.studies.walk.push import protocol_spec

    with pytest.raises(ParameterError, match="duration"):
        protocol_spec("long", WalkSpec(step_time=1.0, double_support=0.1))  # 0.8 x 0.9 s = 0.72 s


def test_the_long_comparison_is_against_atlas_long_push_figures():
    from biped_balance.studies.walk.push import protocol_spec

    spec = protocol_spec("long", WalkSpec(), directions=("forward",))
    result = WalkPushResult(
        spec=spec,
        limits=(PushLimit("forward", 0.1, 0.6, 0.65, True, 6, 3.0),),
        mass=5.3,
        unpushed_fell=False,
        walks=7,
        elapsed_s=1.0,
    )
    (row,) = result.comparison()
    assert row["atlas_dv"] == [1.2, 1.2]
    assert row["atlas_normalised"][0] == pytest.approx(1.2 / math.sqrt(9.81 * 1.09), rel=2e-3)
    assert result.as_dict()["spec"]["protocol"] == "long"


def test_the_lip_ceiling_of_each_direction_and_onset():
    from biped_balance.control.gait.ceiling import push_kick
    from biped_balance.studies.walk.push import lip_ceiling, protocol_spec

    quick = protocol_spec("quick", WalkSpec())
    omega = math.sqrt(9.81 / 0.26)
    by = {(d, p): lip_ceiling(quick, d, p) for d in ("forward", "backward", "inward", "outward") for p in (0.2, 0.7)}
    for c in by.values():
        assert c.kick == pytest.approx(push_kick(0.05, omega=omega), rel=1e-12)
        assert c.dv == pytest.approx((c.capture_distance - c.dcm) / c.kick, rel=1e-12)
    # the walk's DCM leads the stance ankle forward and lies towards the swing foot sideways
    assert by["forward", 0.2].dcm > 0 and by["inward", 0.2].dcm < 0
    assert by["forward", 0.2].dcm == pytest.approx(-by["backward", 0.2].dcm, abs=1e-15)
    # the toe reaches further than the heel; a later onset leaves less time to wait for the step
    for p in (0.2, 0.7):
        assert by["forward", p].dv > by["backward", p].dv
    assert by["forward", 0.7].wait == 0.0 and by["forward", 0.2].wait == pytest.approx(0.25 - 0.08, abs=1e-12)
    assert by["forward", 0.7].dv > by["forward", 0.2].dv
    # sideways without a cross-over: inward only the stance sole's half-width captures
    assert by["inward", 0.2].capture_distance == pytest.approx(0.044, abs=1e-12)
    # a long push spread over 0.32 s moves the DCM less per m/s than a quick one
    long = protocol_spec("long", WalkSpec())
    assert lip_ceiling(long, "backward", 0.1).kick < by["backward", 0.2].kick


def test_the_comparison_says_whether_the_ceiling_beats_atlas():
    result = WalkPushResult(
        spec=WalkPushSpec(directions=("backward",), phases=(0.2, 0.7)),
        limits=(
            PushLimit("backward", 0.2, 0.3, 0.325, True, 7, 3.0),
            PushLimit("backward", 0.7, 0.15, 0.175, True, 7, 3.0),
        ),
        mass=5.3,
        unpushed_fell=False,
        walks=15,
        elapsed_s=1.0,
    )
    (row,) = result.comparison()
    ceilings = result.ceilings()
    assert row["ceiling_dv"] == min(c.dv for c in ceilings) and row["ceiling_phase"] == 0.2
    assert row["ceiling_normalised"] == pytest.approx(row["ceiling_dv"] / math.sqrt(9.81 * 0.26))
    assert row["atlas_possible"] == (row["ceiling_normalised"] > row["atlas_normalised"][1])
    assert result.as_dict()["limits"][1]["lip_ceiling"]["dv"] == ceilings[1].dv


def test_the_stance_cop_needs_an_adaptation_and_is_recorded():
    with pytest.raises(ParameterError, match="stance_cop"):
        WalkPushSpec(stance_cop=True)
    with pytest.raises(ParameterError, match="stance_cop"):
        WalkPushSpec(adaptation="location", stance_cop=1)
    spec = WalkPushSpec(adaptation="location", stance_cop=True, directions=("forward",), phases=(0.2,))
    result = WalkPushResult(
        spec=spec,
        limits=(PushLimit("forward", 0.2, 0.3, 0.325, True, 7, 3.0),),
        mass=5.3,
        unpushed_fell=False,
        walks=8,
        elapsed_s=1.0,
    )
    assert result.as_dict()["spec"]["stance_cop"] is True


def test_an_adaptive_walk_s_recovery_is_monotone_in_dv_where_the_bisection_assumes_it():
    # The bisection takes the limit to be the edge between recovered and fallen pushes. On the
    # default walk with location + timing, quick backward at 45 % (the table's weakest cell, its
    # limit 0.225 m/s, 0.175 before the QP's nominal step was held to the plan): every push up to
    # the first fall recovers and every push from it falls
    # (also checked at 0.05 m/s from 0.05 to 0.8 on six cells of both protocols, docs/walking.md).
    from biped_balance.mujoco.walk import walk_model
    from biped_balance.studies.walk.push import protocol_spec

    walk = WalkSpec()
    spec = protocol_spec("quick", walk, adaptation="location+timing")
    model = walk_model(hip_yaw=walk.steered)
    grid = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4)
    fell = [
        run_walk(walk, model=model, push=spec.push("backward", 0.45, dv), adaptation="location+timing").fell
        for dv in grid
    ]
    first = fell.index(True)
    assert 0 < first < len(grid) and all(fell[first:]) and not any(fell[:first]), fell


def test_an_imported_robot_s_walk_is_pushed_with_its_own_mass_and_model(tmp_path):
    from biped_balance.mujoco.importer import import_robot
    from biped_balance.mujoco.nao import nao_mjcf
    from biped_balance.mujoco.walk import robot_mass
    from biped_balance.mujoco.walk_robot import robot_walk
    from biped_balance.mujoco.walk_spec import robot_spec
    from biped_balance.reports.walk_push import render

    path = tmp_path / "nao.xml"
    path.write_text(nao_mjcf(roll=True))
    pairs = ("ankle_pitch", "hip_pitch", "knee_pitch", "hip_roll", "ankle_roll")
    names = ("ankle_joints", "hip_joints", "knee_joints", "hip_roll_joints", "ankle_roll_joints")
    robot = import_robot(path, **{n: (f"l_{j}", f"r_{j}") for n, j in zip(names, pairs, strict=True)}, l2=0.33).robot
    model, walker = robot_walk(path, robot)
    spec = WalkPushSpec(
        walk=robot_spec(walker, steps=2), step=1, directions=("forward",), phases=(0.45,), tolerance=0.8
    )
    with pytest.raises(ParameterError, match=r"needs its model \(robot_walk\)"):
        run(spec, progress=False)
    with pytest.raises(ParameterError, match=r"adaptation must be none for robot .*the adaptive walk is NAO's"):
        WalkPushSpec(walk=spec.walk, step=1, adaptation="location")
    result = run(spec, progress=False, model=model)
    (lim,) = result.limits
    assert not result.unpushed_fell and lim.bracketed and 0.0 <= lim.recovered < lim.fell <= spec.dv_max
    assert result.mass == pytest.approx(robot_mass(model)) == pytest.approx(walker.mass, rel=1e-6)
    text = render(result)
    assert f"while {walker.name} walks" in text and "its sole (toe" in text and "NAO Δv" not in text
