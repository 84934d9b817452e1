"""`biped-balance simulate`: CSV and JSON output, balance columns, failure events, one-line errors."""

import csv
import json

import pytest


def test_simulate_csv_and_json(run_cli, tmp_path):
    target = tmp_path / "run.csv"
    code, out, _ = run_cli(
        "simulate",
        "--preset",
        "nao",
        "--controller",
        "lqr+pd",
        "--actuation",
        "hip",
        "--r",
        "1",
        "--torque-limit",
        "none",
        "--velocity-limit",
        "none",
        "--push-impulse",
        "0",
        "--x0",
        "0.05,0,0,0",
        "--duration",
        "2",
        "--dt",
        "0.01",
        "--no-events",
        "--out",
        str(target),
        "--json",
    )
    assert code == 0
    payload = json.loads(out)
    assert payload["metrics"]["event"] == "none" and payload["settings"]["controller"] == "lqr+pd"
    with target.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:7] == ["t", "q1", "q2", "dq1", "dq2", "tau1", "tau2"]
    assert len(rows) == 202
    assert float(rows[1][1]) == 0.05 and float(rows[-1][0]) == pytest.approx(2.0)


def test_simulate_text(run_cli):
    code, out, _ = run_cli("simulate", "--controller", "none", "--x0", "0.1,0,0,0", "--push-impulse", "0")
    assert code == 0 and "failed: joint-range" in out  # the hip leaves NAO's range before the fall


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["simulate", "--x0", "1,2,3"], "--x0"),
        (["simulate", "--x0", "a,b,c,d"], "--x0"),
        (["simulate", "--dt", "-0.1"], "--dt"),
        (["simulate", "--duration", "1", "--dt", "0.3"], "multiple"),
        (["simulate", "--torque-limit", "-3"], "--torque-limit"),
        (["simulate", "--paper", "--method", "rk4"], "too large for RK4"),
        (["simulate", "--paper", "--actuation", "ankle+hip"], "--paper"),
        (["simulate", "--out", "."], "is a directory"),
        (["simulate", "--push-impulse", "1", "--push-force", "2"], "not both"),
        (["simulate", "--push-force", "2"], "--push-duration"),
        (["simulate", "--push-impulse", "1", "--push-height", "3"], "height"),
        (["simulate", "--velocity-limit", "0"], "--velocity-limit"),
        (["simulate", "--stance", "hop"], "--stance"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(usage_error, argv, needle):
    usage_error(argv, needle)


def test_bad_input_writes_nothing(run_cli, tmp_path):
    target = tmp_path / "keep.csv"
    target.write_text("old\n")
    code, _, _ = run_cli("simulate", "--x0", "0,0,0", "--out", str(target))
    assert code == 2 and target.read_text() == "old\n"


def test_simulate_with_push_writes_balance_columns(run_cli, tmp_path):
    target = tmp_path / "push.csv"
    code, out, _ = run_cli(
        "simulate",
        "--controller",
        "lqr",
        "--actuation",
        "ankle+hip",
        "--r",
        "1",
        "--x0",
        "0,0,0,0",
        "--push-impulse",
        "0.5",
        "--torque-limit",
        "nao",
        "--velocity-limit",
        "nao",
        "--duration",
        "1",
        "--out",
        str(target),
        "--json",
    )
    assert code == 0
    payload = json.loads(out)
    assert payload["settings"]["push"]["magnitude"] == 0.5
    assert payload["feasibility_nao"]["peak_over_limit"][0] <= 1.0 + 1e-12
    with target.open() as fh:
        rows = list(csv.DictReader(fh))
    assert {"zmp", "cop", "capture_point", "toe_margin", "heel_margin", "grf_x", "grf_z", "com_x"} <= set(rows[0])
    for row in rows[::50]:
        assert abs(float(row["zmp"]) - float(row["cop"])) < 1e-9
    assert float(rows[0]["dq1"]) > 0  # the push set the robot moving forward


def test_simulate_reports_a_failure_event(run_cli):
    code, out, _ = run_cli(
        "simulate",
        "--controller",
        "lqr",
        "--actuation",
        "ankle+hip",
        "--r",
        "1",
        "--x0",
        "0,0,0,0",
        "--push-force",
        "60",
        "--push-duration",
        "0.05",
        "--duration",
        "1",
        "--json",
    )
    payload = json.loads(out)
    assert code == 0 and payload["metrics"]["event"] in ("tip-toe", "slip", "joint-range", "diverged")
    assert payload["metrics"]["recovered"] is False


def test_out_ending_in_a_separator_is_a_folder(run_cli, tmp_path):
    # the defect: --out FILE/ wrote over FILE (Path() drops the trailing separator)
    target = tmp_path / "keep.csv"
    target.write_text("old\n")
    code, out, err = run_cli("simulate", "--out", f"{target}/")
    assert code == 2 and out == "" and "is a file" in err and err.count("\n") == 1
    assert target.read_text() == "old\n"
    code, out, _ = run_cli("simulate", "--duration", "0.2", "--out", f"{tmp_path / 'runs'}/")
    assert code == 0 and (tmp_path / "runs" / "simulation.csv").is_file()


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--duration", "1e12"],
        ["animate", "--duration", "1e6"],
        ["basin", "--grid", "100000x100000"],
    ],
)
def test_sizes_beyond_the_cap_are_one_line_before_allocation(usage_error, argv, tmp_path):
    usage_error([*argv, "--out", str(tmp_path / "x")], "the cap is")
    assert not (tmp_path / "x").exists()


def test_default_run_recovers_on_nao(run_cli):
    code, out, _ = run_cli("simulate", "--json")
    payload = json.loads(out)
    assert code == 0 and payload["metrics"]["event"] == "none" and payload["failure_reason"] is None
    assert payload["metrics"]["recovered"] is True and payload["settings"]["push"]["magnitude"] == 1.0
    assert max(payload["feasibility_nao"]["peak_over_limit"]) <= 1.0 + 1e-12


def test_paper_design_fails_and_says_why(run_cli):
    code, out, _ = run_cli("simulate", "--paper")
    assert code == 0
    failed = next(line for line in out.splitlines() if line.startswith("failed at once:"))
    # the paper's R = 1e-11 gain asks for far more than NAO's torque at the first instant
    assert "at t = 0 s" in failed and "too aggressive" in failed and "x NAO's" in failed


def test_simulate_robot_runs_on_the_robots_own_limits_foot_and_ranges(run_cli):
    # Independent route: the library simulate with the robot file's limits and foot, by hand.
    from numpy.testing import assert_allclose

    from biped_balance.control.law import lqr_controller
    from biped_balance.control.lqr import lqr
    from biped_balance.model.events import FailureCriteria
    from biped_balance.model.linearize import linearize
    from biped_balance.model.pushes import Push
    from biped_balance.robots import robot_preset
    from biped_balance.sim.simulate import simulate

    h1 = robot_preset("unitree-h1")
    code, out, _ = run_cli("simulate", "--robot", "unitree-h1", "--push-impulse", "3", "--json")
    assert code == 0
    metrics = json.loads(out)["metrics"]
    design = lqr(linearize(h1.params, model="physical", actuation="ankle+hip"), Q=[1.0] * 4, R=1.0)
    law = lqr_controller(design, torque_limit=h1.torque_limit, velocity_limit=h1.velocity_limit)
    criteria = FailureCriteria(foot=h1.foot, joint_range=h1.joint_range)
    push = Push("impulse", 3.0, h1.params.l1 + h1.params.lc2)
    traj = simulate(h1.params, law, [0, 0, 0, 0], duration=3.0, dt=0.01, push=push, criteria=criteria)
    assert metrics["event"] == "none"
    # the ankle works beyond NAO's 6.05 N·m: the robot's own limit (80 N·m) applies
    assert 6.05 < metrics["peak_torque"][0] <= h1.torque_limit[0]
    assert_allclose(metrics["peak_torque"], traj.metrics.peak_torque, rtol=1e-9)


@pytest.mark.parametrize("by", ["name", "file"])
def test_simulate_reads_the_robot_once(run_cli, robot_reads, tmp_path, by):
    # params, failure criteria, actuator limits and the controller all need the robot: one read serves them
    from biped_balance.io.robot_file import write_robot
    from biped_balance.robots import robot_preset

    path = write_robot(robot_preset("unitree-h1"), tmp_path / "h1.toml")
    robot_reads.clear()
    code, out, _ = run_cli("simulate", "--robot", "unitree-h1" if by == "name" else str(path), "--duration", "0.5")
    assert code == 0 and "peak torque" in out
    assert len(robot_reads) == 1, robot_reads


@pytest.mark.parametrize("name", ["mpc", "capture-point"])
def test_simulate_a_policy_equals_the_library_run(run_cli, tmp_path, name):
    pytest.importorskip("daqp")
    import numpy as np
    from numpy.testing import assert_allclose

    from biped_balance.control.strategies import StrategySettings, strategy_law
    from biped_balance.model.events import FailureCriteria
    from biped_balance.model.params import preset
    from biped_balance.model.pushes import Push
    from biped_balance.sim.policy_loop import simulate_policy

    target = tmp_path / "run.csv"
    argv = ["simulate", "--controller", name, "--push-impulse", "2.2", "--duration", "1.5", "--dt", "0.002"]
    code, out, _ = run_cli(*argv, "--out", str(target), "--json")
    assert code == 0
    payload = json.loads(out)
    assert payload["settings"]["controller"] == name and payload["settings"]["period"] == pytest.approx(0.01)
    nao = preset("nao")
    law = strategy_law(name, nao, StrategySettings(dt=0.002))
    push = Push("impulse", 2.2, nao.l1 + nao.lc2)
    ref = simulate_policy(nao, law, np.zeros(4), duration=1.5, dt=0.002, push=push, criteria=FailureCriteria())
    with target.open() as fh:
        rows = list(csv.reader(fh))
    table = np.array([[float(v) for v in r[:7]] for r in rows[1:]])
    assert table.shape[0] == ref.t.size
    assert_allclose(table[:, 1:5], ref.x, rtol=0, atol=1e-9)
    assert_allclose(table[:, 5:7], ref.u, rtol=0, atol=1e-9)
    assert payload["metrics"]["event"] == str(ref.event)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["simulate", "--controller", "mpc", "--q", "2"], "own weights"),
        (["simulate", "--controller", "mpc", "--paper"], "--paper"),
        (["simulate", "--controller", "capture-point", "--torque-limit", "none"], "--torque-limit"),
        (["simulate", "--controller", "mpc", "--dynamics", "linear"], "nonlinear"),
    ],
)
def test_policy_controllers_refuse_what_they_ignore(usage_error, argv, needle):
    pytest.importorskip("daqp")
    usage_error(argv, needle)


def test_simulate_says_the_push_and_that_it_recovered(run_cli):
    code, out, _ = run_cli("simulate")
    assert code == 0
    assert "push: impulse 1 N·s forward at 0.3283 m above the ankle (the trunk's CoM), t = 0 s" in out
    assert "recovered: return time" in out and "overshoot" in out


def test_a_failure_at_once_prints_no_meaningless_metrics(run_cli):
    code, out, _ = run_cli("simulate", "--paper")
    assert code == 0
    assert "failed at once: slip at t = 0 s" in out
    for meaningless in ("band 0 rad", "effort", "overshoot", "return time"):
        assert meaningless not in out, meaningless
    code, out, _ = run_cli("simulate", "--push-impulse", "0", "--duration", "0.5")
    assert code == 0 and "push: none" in out and "nothing to recover from" in out and "band" not in out
