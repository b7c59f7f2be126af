"""Each bad input raises the right exception, with the located message of the CLI."""

import numpy as np
import pytest

import shoal


def test_a_missing_world_file_is_a_world_error(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(shoal.WorldError, match="nope.toml: cannot read the file"):
        shoal.Sim(path)


def test_a_bad_key_in_a_world_file_is_a_located_world_error(docking_world, tmp_path):
    text = docking_world.read_text().replace("duration_s = 40.0", "duration_s = -1.0")
    text = text.replace('file = "vehicles/', f'file = "{docking_world.parent}/vehicles/')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.startswith("duration_s"))
    with pytest.raises(shoal.WorldError) as info:
        shoal.Sim(bad)
    message = str(info.value)
    assert message.startswith(f"{bad}:{line}: `simulation.duration_s`"), message
    assert isinstance(info.value, shoal.ShoalError)


def test_a_bad_frame_file_is_a_frame_error(paper_frame, tmp_path):
    with pytest.raises(shoal.FrameError, match="cannot read the file"):
        shoal.render(tmp_path / "missing.toml")
    no_pose = tmp_path / "no_pose.toml"
    text = paper_frame.read_text()
    no_pose.write_text(text[: text.index("[pose]")])
    with pytest.raises(shoal.FrameError, match="`pose`: table missing"):
        shoal.render(no_pose)
    typo = tmp_path / "typo.toml"
    typo.write_text(text.replace("wavelength_nm = 450.0", "wavelenght_nm = 450.0"))
    with pytest.raises(shoal.FrameError, match="typo.toml:"):
        shoal.estimate(np.zeros((4, 4), np.uint8), typo)


def test_bad_images_are_value_or_type_errors(paper_frame):
    with pytest.raises(TypeError, match="uint8"):
        shoal.estimate(np.zeros((10, 10, 3), np.float32), paper_frame)
    with pytest.raises(ValueError, match="H×W×3 or H×W"):
        shoal.estimate(np.zeros((10, 10, 4), np.uint8), paper_frame)
    with pytest.raises(ValueError, match="mode"):
        shoal.estimate(np.zeros((10, 10), np.uint8), paper_frame, mode="fast")


def test_bad_vehicle_names_and_controllers_are_sim_errors(docking_world):
    sim = shoal.Sim(docking_world, duration_s=1.0)
    with pytest.raises(shoal.SimError, match="vehicle `nobody`: no such vehicle"):
        sim.observation("nobody")
    with pytest.raises(shoal.SimError, match="vehicle `nobody`"):
        sim.truth("nobody")
    with pytest.raises(shoal.SimError, match="vehicle `nobody`"):
        sim.set_controller("nobody", lambda obs: {})
    with pytest.raises(TypeError, match="callable"):
        sim.set_controller("remus", 42)
    sim.set_controller("remus", lambda obs: {"propeller_rpm": 900.0, "rudder": 0.0})
    with pytest.raises(shoal.SimError, match="unknown key `rudder`"):
        sim.step()
    sim = shoal.Sim(docking_world, duration_s=1.0)
    sim.set_controller("remus", lambda obs: [1, 2, 3])
    with pytest.raises(shoal.SimError, match="must return a dict"):
        sim.step()
    sim = shoal.Sim(docking_world, duration_s=1.0)
    sim.set_controller(
        "remus",
        lambda obs: {"propeller_rpm": float("nan"), "rudder_deg": 0.0, "stern_deg": 0.0},
    )
    with pytest.raises(shoal.SimError, match="finite"):
        sim.step()
    sim = shoal.Sim(docking_world, duration_s=1.0)
    sim.set_controller(
        "remus",
        lambda obs: {"propeller_rpm": 0.0, "rudder_deg": 0.0, "stern_deg": 0.0, "mode": "nap"},
    )
    with pytest.raises(shoal.SimError, match="unknown mode `nap`"):
        sim.step()


def test_a_bad_duration_is_a_value_error(docking_world):
    with pytest.raises(ValueError, match="duration_s"):
        shoal.Sim(docking_world, duration_s=0.0)
