"""Tuning with guarantees (dp_hil/campaign/tune.py): the stability conditions refuse a candidate
before it is simulated; a study is a function of its seed and batch, interrupted or not; the
knee is the front's point nearest the utopia point; bad input refused by name."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import yaml

from dp_hil.campaign.tune import (
    DOFS,
    Counts,
    Tuning,
    front,
    in_process,
    knee,
    study_name,
    tune,
)
from dp_hil.cli import main
from dp_hil.cli.tune import seas_of
from dp_hil.scenario.scenario import read_scenario_data, scenario_from_dict
from test.paths import SCENARIOS
from test.processes import group_ends

PAPER = read_scenario_data(SCENARIOS / "paper.yaml")
SHORT = {**PAPER, "duration_s": 1.0, "rate_hz": 20.0}


def tuning(**kwargs: Any) -> Tuning:
    values: dict[str, Any] = {
        "seas": {"paper": SHORT},
        "law": "backstepping",
        "objectives": ("position_rms", "thrust_variation"),
        "seeds": (1, 2),
        "held_out": (3,),
    }
    return Tuning(**{**values, **kwargs})


def per_dof(**gains: float) -> dict[str, float]:
    return {f"{k}.{dof}": v for k, v in gains.items() for dof in ("surge", "sway", "yaw")}


def test_the_papers_conditions_refuse_a_candidate_before_it_is_simulated() -> None:
    t = tuning()
    assert t.infeasible(per_dof(K0=5.0, K1=2.0, K2=7.0)) is None  # the paper's gains
    assert "eq 18-19" in (t.infeasible(per_dof(K0=5.0, K1=0.2, K2=7.0)) or "")  # K1 > I/2
    assert "eq 18-19" in (t.infeasible(per_dof(K0=5.0, K1=2.0, K2=0.6)) or "")  # K2 > I
    assert "eq 11" in (t.infeasible(per_dof(K0=0.3, K1=2.0, K2=7.0)) or "")  # the observer's


def test_pids_bandwidth_is_bounded_by_the_vessel_the_sample_rate_and_the_damping() -> None:
    t = tuning(law="pid")
    assert t.infeasible(per_dof(omega=0.5)) is None
    assert "d / (3 m)" in (t.infeasible(per_dof(omega=0.011)) or "")  # kd < 0 below it
    slow = tuning(law="pid", seas={"slow": {**SHORT, "rate_hz": 5.0}})
    assert "is unstable" in (slow.infeasible(per_dof(omega=4.0)) or "")  # the sampled loop
    # stable at 5 Hz, but its poles damped less than 0.9: a stricter bound refuses it
    assert slow.infeasible(per_dof(omega=1.0)) is None
    strict = tuning(law="pid", seas={"slow": {**SHORT, "rate_hz": 5.0}}, min_damping=0.9)
    assert "damping bound" in (strict.infeasible(per_dof(omega=1.0)) or "")


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        ({"objectives": ("position_rms", "speed")}, "unknown objective 'speed'"),
        ({"objectives": ("position_rms",)}, "choose 2 or 3 different objectives"),
        ({"law": "mpc"}, "unknown law 'mpc'"),
        ({"gains": ("K9",)}, "unknown gain 'K9' of backstepping"),
        ({"ranges": {"K1": (2.0, 1.0)}}, "K1: need 0 < LOW < HIGH"),
        ({"held_out": (2,)}, "held-out seeds must be others"),
    ],
)
def test_bad_input_is_refused_by_name(kwargs: dict[str, Any], reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        tuning(**kwargs)


def test_a_space_without_a_feasible_candidate_is_refused_before_any_trial() -> None:
    with pytest.raises(ValueError, match=r"no feasible candidate: .*eq 18-19"):
        tuning(ranges={"K1": (0.01, 0.4)}).probe()
    tuning().probe()  # the default space holds the paper's gains


def test_a_budget_of_zero_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="a budget of at least 1 trial"):
        tune(tuning(), 0, tmp_path, in_process)


def test_the_same_seed_gives_the_same_trials_interrupted_or_not(tmp_path: Path) -> None:
    t = tuning(ranges={"K1": (0.3, 5.0)})  # some candidates break eq 18-19: never simulated
    whole, counts = tune(t, 6, tmp_path / "whole", in_process, seed=7, batch=3)
    tune(t, 3, tmp_path / "parts", in_process, seed=7, batch=3)  # interrupted after a batch
    resumed, again = tune(t, 6, tmp_path / "parts", in_process, seed=7, batch=3)

    def trials(study: Any) -> list[tuple[Any, ...]]:
        return [(t.params, t.values, t.state) for t in study.trials]

    assert trials(resumed) == trials(whole)
    assert counts.simulated + counts.infeasible == 6
    assert (again.simulated, again.infeasible) == (counts.simulated, counts.infeasible)
    infeasible = [t for t in whole.trials if t.user_attrs.get("infeasible")]
    assert len(infeasible) == counts.infeasible
    assert all("eq 18-19" in t.user_attrs["infeasible"] for t in infeasible)
    assert all(t.values is None for t in infeasible)  # refused, not simulated
    assert front(whole)  # and the feasible ones made a front


def test_a_new_study_starts_from_the_scenarios_own_gains(tmp_path: Path) -> None:
    """Trial 0 is the hand-tuned design (the paper's K0 5, K1 2, K2 7), run as the scenario
    runs it; --start none leaves every trial to the sampler; a gain outside the box is clipped
    to it."""
    t = tuning(ranges={"K1": (0.3, 5.0)})
    study, _ = tune(t, 2, tmp_path / "own", in_process, seed=7, batch=2)
    assert study.trials[0].params == per_dof(K0=5.0, K1=2.0, K2=7.0)
    [runs] = in_process([t.cells(None, t.seeds)])
    assert study.trials[0].values == t.objectives_of([r["metrics"] for r in runs])
    resumed, _ = tune(t, 4, tmp_path / "own", in_process, seed=7, batch=2)
    assert [x.params for x in resumed.trials].count(study.trials[0].params) == 1  # not again
    bare, _ = tune(t, 2, tmp_path / "none", in_process, seed=7, batch=2, start=False)
    assert bare.trials[0].params != study.trials[0].params
    assert tuning(ranges={"K1": (3.0, 5.0)}).own() == per_dof(K0=5.0, K1=3.0, K2=7.0)
    csad = read_scenario_data(SCENARIOS / "csad_calm.yaml")  # K2 = 2 omega M: a matrix
    own = tuning(seas={"csad": csad}).own()
    m = scenario_from_dict(csad).params["controller"]["gains.K2"]
    assert own is not None and [own[f"K2.{dof}"] for dof in DOFS] == m[::4]


def test_a_study_stopped_while_a_batch_ran_goes_on_as_if_never_stopped(tmp_path: Path) -> None:
    t = tuning()
    whole, _ = tune(t, 6, tmp_path / "whole", in_process, seed=3, batch=2)
    batches = 0

    def stopped_in_the_second_batch(jobs: Any) -> Any:
        nonlocal batches
        batches += 1
        if batches == 2:
            raise KeyboardInterrupt  # Ctrl-C while the batch's runs are out
        return in_process(jobs)

    with pytest.raises(KeyboardInterrupt):
        tune(t, 6, tmp_path / "cut", stopped_in_the_second_batch, seed=3, batch=2)
    resumed, counts = tune(t, 6, tmp_path / "cut", in_process, seed=3, batch=2)

    def trials(study: Any) -> list[tuple[Any, ...]]:
        return [(t.number, t.params, t.values, t.state) for t in study.trials]

    assert trials(resumed) == trials(whole)
    assert counts.simulated + counts.repeated + counts.infeasible == 6


def test_the_knee_is_the_fronts_point_nearest_the_utopia_point() -> None:
    points = [SimpleNamespace(values=v) for v in ([1.0, 10.0], [1.5, 3.0], [2.5, 1.0])]
    # log-scaled: (0, 1), (0.44, 0.52), (1, 0): the middle one is nearest (0, 0)
    assert knee(points) is points[1]


def test_a_front_end_that_lost_the_station_does_not_choose_the_knee() -> None:
    """Scaled linearly over the whole front, 1000 mm squashes 4-30 mm together and the knee
    would be 30 mm for half the thrust variation; the knee is of the part within 3 x the best
    position (4, 4.5, 6 mm), on a log scale: (0, 1), (0.29, 0.26), (1, 0)."""
    values = ([4.0, 1.0], [4.5, 0.6], [6.0, 0.5], [30.0, 0.3], [1000.0, 0.29])
    points = [SimpleNamespace(values=v) for v in values]
    assert knee(points) is points[1]
    with pytest.raises(ValueError, match="front is empty"):
        knee([])


def test_an_objective_alike_over_the_front_does_not_choose_the_knee() -> None:
    """Every trial saturated alike (CSAD in calm water: thrust variation 0.1857 N on each, in
    its last digits apart): scaled to [0, 1] they would pick 354 mm over 327 mm; below 1 %
    apart they are alike, and the better position is the knee."""
    values = ([326.8, 0.18570003], [353.9, 0.18570001], [356.1, 0.18570000])
    points = [SimpleNamespace(values=v) for v in values]
    assert knee(points) is points[0]


def test_pid_gains_derived_from_a_vessel_hold_the_damping_bound_per_dof() -> None:
    """CSAD's sway and yaw, the OSV's yaw are damped faster than the vessel's bandwidth: there
    PID's omega is 1.02 x d / (3 m) (else kd < 0, and the scenario's PID would not build)."""
    import numpy as np

    from dp_hil.scenario.scenario import bandwidth, pid_bandwidth
    from dp_hil.scenario.vessels import load_vessel

    for name in ("cs2", "csad", "osv"):
        spec = load_vessel(name)
        m, d = np.diag(np.asarray(spec.model.M)), np.diag(np.asarray(spec.model.D))
        omega = np.asarray(pid_bandwidth(spec))
        assert np.all(3.0 * m * omega - d > 0.0)
        assert np.allclose(omega, np.maximum(bandwidth(spec), 1.02 * d / (3.0 * m)))
    for name in ("csad_calm", "osv_moderate"):
        data = {**read_scenario_data(SCENARIOS / f"{name}.yaml"), "control_law": "pid"}
        assert scenario_from_dict(data).controller is not None  # builds


def test_the_search_box_goes_to_any_vessel_by_froude_similarity() -> None:
    """CyberShip II's box (r = 1) as it is; CSAD's (r = 2.05) a rate x r^-0.5, K2 in surge and
    sway x r^2.5, in yaw x r^4.5: its own derived gains inside it (they were outside, and eq
    18-19 Froude-scaled refused every trial), a range given by hand as it is."""
    csad = read_scenario_data(SCENARIOS / "csad_calm.yaml")
    t = tuning(seas={"csad": csad})
    r = t.reference_scale
    assert r == pytest.approx(2.054, abs=1e-3)
    assert t.bounds["K1.sway"] == pytest.approx((0.4 * r**-0.5, 20.0 * r**-0.5))
    assert t.bounds["K2.surge"] == pytest.approx((0.8 * r**2.5, 50.0 * r**2.5))
    assert t.bounds["K2.yaw"] == pytest.approx((0.8 * r**4.5, 50.0 * r**4.5))
    own = scenario_from_dict(csad).controller.config.law
    for i, dof in enumerate(DOFS):
        low, high = t.bounds[f"K2.{dof}"]
        assert low < own.K2[i, i] < high
    t.probe()  # feasible candidates in it
    assert tuning().bounds["K2.yaw"] == (0.8, 50.0)  # CyberShip II
    assert tuning(seas={"csad": csad}, ranges={"K2": (1.0, 9.0)}).bounds["K2.yaw"] == (1.0, 9.0)


def test_dp_hil_tune_writes_the_front_the_knee_and_the_held_out_comparison(
    tmp_path: Path,
) -> None:
    argv = ["tune", str(SCENARIOS / "paper.yaml"), "--law", "pid", "--trials", "4",
            "--seeds", "1", "--held-out", "2", "--duration", "1", "--rate-hz", "20",
            "--range", "omega=0.1:1", "--workers", "1", "--batch", "2",
            "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    data = json.loads((tmp_path / "front.json").read_text())
    assert data["simulated"] + data["infeasible"] == 4 and data["front"]
    assert data["held_out_seeds"] == [2, 3] and set(data["held_out"]) == {"knee", "scenario's own"}
    knee_scenario = yaml.safe_load((tmp_path / "knee.yaml").read_text())
    assert knee_scenario["control_law"] == "pid"
    assert knee_scenario["pid"]["omega"] == [data["knee"]["params"][f"omega.{d}"] for d in DOFS]
    assert scenario_from_dict(knee_scenario).controller is not None  # dp-hil run takes it
    assert "Held out (seeds 2, 3, never searched)" in (tmp_path / "tune.md").read_text()
    assert (tmp_path / "front.png").read_bytes()[:4] == b"\x89PNG"
    # the same study again: resumed from its store, nothing asked anew
    assert main(argv) == 0
    assert json.loads((tmp_path / "front.json").read_text())["trials"] == data["trials"]
    # the knee made again from front.json alone: its objectives bit for bit
    assert main(["rerun", str(tmp_path)]) == 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--objectives", "position_rms,speed"], "unknown objective 'speed'"),
        (["--gains", "K7"], "unknown gain 'K7' of backstepping"),
        (["--trials", "0"], "a budget of at least 1 trial"),
        (["--range", "K1=0.01:0.4"], "the search space holds no feasible candidate"),
        (["--range", "K1=fast"], "expected GAIN=LOW:HIGH"),
    ],
)
def test_bad_tuning_input_is_one_line_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["tune", str(SCENARIOS / "paper.yaml"), *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and err.count("\n") == 0


def test_a_refusal_is_counted_by_the_condition_it_names() -> None:
    counts = Counts()
    for values in (per_dof(K0=5.0, K1=0.2, K2=7.0), per_dof(K0=5.0, K1=0.3, K2=7.0)):
        counts.refused(tuning().infeasible(values) or "")
    assert counts.reasons == {"the closed-loop condition K1 > I/2 of eq 18-19": 2}


def test_a_candidate_asked_again_is_told_its_stored_values_not_simulated_again(
    tmp_path: Path,
) -> None:
    import optuna

    t = tuning()
    paper = per_dof(K0=5.0, K1=2.0, K2=7.0)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        storage=f"sqlite:///{tmp_path / 'study.db'}", study_name=study_name(t, 1, "nsga2", 2),
        directions=["minimize", "minimize"],
    )  # fmt: skip
    for _ in range(3):  # the same candidate three times: twice in the first batch, once after
        study.enqueue_trial(paper)
    jobs: list[int] = []

    def counting(batch: list[Any]) -> list[list[dict[str, Any]]]:
        jobs.append(len(batch))
        return in_process(batch)

    done, counts = tune(t, 3, tmp_path, counting, seed=1, batch=2)
    assert jobs == [1]  # one simulation of it, for all three trials
    assert (counts.simulated, counts.repeated) == (1, 2)
    values = [tr.values for tr in done.trials]
    assert values[0] == values[1] == values[2] and values[0] is not None
    assert [tr.number for tr in front(done)] == [0]  # on the front once
    _, again = tune(t, 3, tmp_path, counting, seed=1, batch=2)  # counted so on a resume too
    assert (again.simulated, again.repeated) == (1, 2) and jobs == [1]


def test_the_estimators_bandwidth_is_searched_when_the_sensors_are_measured() -> None:
    sea = read_scenario_data(SCENARIOS / "sea_moderate.yaml")
    t = tuning(seas={"moderate": sea}, law="pid")
    assert [g.key for g in t.space] == ["omega", "bandwidth_rad_s"]
    assert [g.key for g in tuning(law="pid").space] == ["omega"]  # ideal sensors: no estimator
    values = {**per_dof(omega=0.5), "bandwidth_rad_s": 0.8}
    assert t.candidate_data(values, 1)["estimator"]["bandwidth_rad_s"] == 0.8
    assert t.infeasible(values) is None
    too_fast = t.infeasible({**values, "bandwidth_rad_s": 50.0})
    assert too_fast is not None and "estimator.bandwidth_rad_s" in too_fast


def test_a_campaign_gives_its_seas_and_a_trial_runs_each_on_every_seed(tmp_path: Path) -> None:
    campaign = tmp_path / "two_seas.yaml"
    campaign.write_text(yaml.safe_dump({
        "name": "two_seas", "duration_s": 1.0,
        "axes": {
            "scenario": {"calm": str(SCENARIOS / "paper.yaml"),
                         "slow": str(SCENARIOS / "paper_saturated.yaml")},
            "controller": {"pid": {"control_law": "pid", "observer": "none"}},
            "seed": [1, 2],
        },
    }))  # fmt: skip
    seas, name = seas_of(str(campaign))
    assert name == "two_seas" and list(seas) == ["calm", "slow"]
    assert all(d["duration_s"] == 1.0 for d in seas.values())
    t = tuning(seas=seas, law="pid", seeds=(1, 2, 3), held_out=(4,))
    cells = t.cells(per_dof(omega=0.5), t.seeds)
    assert len(cells) == 6  # 2 seas x 3 seeds
    out = tmp_path / "out"
    argv = ["tune", str(campaign), "--law", "pid", "--trials", "2", "--seeds", "1",
            "--held-out", "1", "--rate-hz", "20", "--thrust-limits", "4,4,2",
            "--range", "omega=0.2:1", "--workers", "1", "--batch", "2",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    data = json.loads((out / "front.json").read_text())
    assert data["seas"] == ["calm", "slow"]
    assert {"knee @ calm", "knee @ slow", "scenario's own @ slow"} <= set(data["held_out"])
    for sea in ("calm", "slow"):
        scenario = yaml.safe_load((out / f"knee-{sea}.yaml").read_text())
        assert scenario["allocation"]["thrust_limits_N"] == [4.0, 4.0, 2.0]
        assert scenario_from_dict(scenario).controller is not None


def test_pids_search_starts_above_its_closed_form_bound_per_dof() -> None:
    """omega > d / (3 m) (else kd < 0) is a formula of the model: the search range's low end is
    raised to it per DOF (2 % margin), so no trial is spent on a candidate the contract would
    refuse by it; the box's own low end stays where it is higher."""
    bounds = tuning(law="pid").bounds  # paper: m 25.8, 33.8, 2.76; d 2, 7, 0.5
    expected = [1.02 * d / (3 * m) for d, m in ((2.0, 25.8), (7.0, 33.8), (0.5, 2.76))]
    assert [bounds[f"omega.{dof}"][0] for dof in DOFS] == pytest.approx(expected)
    assert bounds["omega.surge"][1] == 2.0
    narrow = tuning(law="pid", ranges={"omega": (0.1, 1.0)}).bounds
    assert narrow["omega.sway"] == (0.1, 1.0)
    lowest = {name: low for name, (low, _) in bounds.items()}
    assert tuning(law="pid").infeasible(lowest) is None  # every DOF at its low end: feasible
    assert tuning().bounds["K1.surge"] == (0.4, 20.0)  # backstepping: the box as it is


def test_ctrl_c_at_a_terminal_stops_the_study_and_its_workers_without_a_traceback(
    tmp_path: Path,
) -> None:
    """Ctrl-C reaches the whole process group, the embedded workers too: the study says what
    it stored, exit 130, and every process of it ends (no worker's KeyboardInterrupt)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-m", "dp_hil", "tune", str(SCENARIOS / "paper.yaml"), "--duration",
           "4", "--rate-hz", "20", "--trials", "8", "--batch", "2", "--seeds", "1",
           "--held-out", "1", "--workers", "2", "--dashboard", "none", "--out",
           str(tmp_path / "study")]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    assert proc.stderr is not None
    try:
        for line in proc.stderr:
            if "2/8:" in line:  # the second batch is out on the workers now
                break
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
        err = proc.stderr.read()
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "tune interrupted" in err and "Traceback" not in err, err
    assert group_ends(proc.pid)
