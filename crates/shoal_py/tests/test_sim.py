"""The closed loop from Python: the built-in docking, Python controllers, determinism."""

import math
import traceback

import numpy as np
import pytest

import shoal
from python_controller import PdDocking


def test_builtin_docking_world_docks_through_run(docking_world):
    sim = shoal.Sim(docking_world)
    summary = sim.run()
    assert summary["success"], summary["reason"]
    assert sim.finished
    truth = sim.truth("remus")["docking"]
    assert truth["captured"] and truth["outcome"] == "Captured"
    # The stop rule ends the run one second after the capture, long before the 40 s duration.
    assert summary["simulated_s"] < 0.5 * summary["duration_s"]
    assert summary["vehicles"][0]["phases"][-1] == "docking_captured"
    traj = sim.trajectory()
    remus = traj["vehicle"] == "remus"
    assert remus.sum() == len(traj["t"]) > 100
    assert traj["phase"][-1] == "docking_captured"


def test_a_python_pd_controller_docks(docking_world):
    sim = shoal.Sim(docking_world)
    pd = PdDocking()
    sim.set_controller("remus", pd)
    summary = sim.run()
    truth = sim.truth("remus")["docking"]
    assert truth["captured"], (summary["reason"], truth)
    # Called once per control (physics) step.
    assert pd.calls == round(sim.time / sim.dt)
    assert summary["lateral_error_at_mouth_m"] < 0.15
    assert summary["success"], summary["reason"]


def test_rudder_hard_over_does_not_dock(docking_world):
    sim = shoal.Sim(docking_world, duration_s=20.0)
    sim.set_controller(
        "remus", lambda obs: {"propeller_rpm": 1000.0, "rudder_deg": 30.0, "stern_deg": 0.0}
    )
    summary = sim.run()
    truth = sim.truth("remus")
    assert not truth["docking"]["captured"]
    assert not summary["success"]
    # The demand was clamped to the fins' limit (13.6°) and the vehicle turned away.
    assert max(abs(f) for f in truth["fins_deg"]) == pytest.approx(13.6, abs=0.1)
    yaw = np.unwrap(np.radians(sim.trajectory()["yaw_deg"]))
    assert abs(yaw[-1] - yaw[0]) > math.pi / 2
    assert truth["docking"]["distance_to_mouth_m"] > 5.0


def test_the_same_seed_gives_identical_trajectories(docking_world):
    def run(seed):
        sim = shoal.Sim(docking_world, seed=seed, duration_s=2.0)
        sim.run()
        return sim.trajectory()

    a, b, c = run(7), run(7), run(8)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    # The seed does reach the noise: another seed gives another run.
    assert not np.array_equal(a["yaw_deg"], c["yaw_deg"])


def test_observation_holds_navigation_tracks_and_estimates_never_truth(docking_world):
    sim = shoal.Sim(docking_world, duration_s=1.0)
    sim.step(60)
    obs = sim.observation("remus")
    assert set(obs) == {"t", "vehicle", "nav", "watched", "mode", "events", "command"}
    assert obs["mode"].startswith("docking_")
    w = obs["watched"][0]
    assert w["name"] == "dock" and w["kind"] == "station"
    assert w["track"]["state"] in ("tentative", "tracking")
    est = w["last_estimate"]
    assert est is not None and est["stamp"] <= obs["t"] - 0.1 + 1e-9  # after the latency
    # The navigation is noisy (sensor noise), not the truth.
    truth = sim.truth("remus")
    assert obs["nav"]["depth"] != truth["position"][2]
    assert abs(obs["nav"]["depth"] - truth["position"][2]) < 0.1


def test_an_exception_in_the_controller_stops_the_run_with_its_traceback(docking_world):
    sim = shoal.Sim(docking_world)

    def broken_controller(obs):
        if obs["t"] >= 0.5:
            raise RuntimeError("controller bug at 0.5 s")
        return {"propeller_rpm": 1000.0, "rudder_deg": 0.0, "stern_deg": 0.0}

    sim.set_controller("remus", broken_controller)
    with pytest.raises(RuntimeError, match="controller bug") as info:
        sim.run()
    frames = [f.name for f in traceback.extract_tb(info.value.__traceback__)]
    assert "broken_controller" in frames
    assert sim.finished
    assert 0.5 <= sim.time < 0.6
    assert "Python controller" in sim.summary()["reason"]


def test_summary_matches_the_cli(docking_world, tmp_path):
    """Same world, same seed: the Python run and `shoal run` give the same summary figures
    and the same trajectory (when the CLI binary is built)."""
    import json
    import os
    import shutil
    import subprocess
    from pathlib import Path

    target = os.environ.get("CARGO_TARGET_DIR")
    exe = Path(target) / "debug" / "shoal" if target else None
    if exe is None or not exe.exists():
        exe = shutil.which("shoal")
    if exe is None:
        pytest.skip("the shoal CLI is not built")
    world = tmp_path / "short.toml"
    text = docking_world.read_text().replace("duration_s = 40.0", "duration_s = 3.0")
    text = text.replace('file = "vehicles/', f'file = "{docking_world.parent}/vehicles/')
    world.write_text(text)
    out = tmp_path / "out"
    subprocess.run([str(exe), "run", str(world), "--out", str(out)], check=False, capture_output=True)
    cli = json.loads((out / "summary.json").read_text())
    sim = shoal.Sim(world)
    py = sim.run()
    drop = {"wall_time_s", "real_time_factor", "time_s"}
    assert {k: v for k, v in py.items() if k not in drop} == {
        k: v for k, v in cli.items() if k not in drop
    }
    lines = (out / "trajectory.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header == list(sim.trajectory().keys())
    rows = [line.split(",") for line in lines[1:]]
    traj = sim.trajectory()
    assert len(rows) == len(traj["t"])
    for j, name in enumerate(header):
        col = traj[name]
        if col.dtype.kind == "U":
            assert [r[j] for r in rows] == col.tolist(), name
        else:
            csv = np.array([float(r[j]) if r[j] else np.nan for r in rows])
            np.testing.assert_array_equal(csv, col, err_msg=name)
