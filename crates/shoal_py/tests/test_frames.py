"""Single frames: render, then estimate, checked against the frame file's own pose."""

import sys

import numpy as np
import pytest

import shoal

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_render_then_estimate_round_trips_within_a_thousandth(paper_frame):
    image = shoal.render(paper_frame)
    assert image.shape == (1080, 1920, 3) and image.dtype == np.uint8
    assert image.max() > 100  # the beams are there
    result = shoal.estimate(image, paper_frame)
    assert result["ok"], result
    # The pose the frame file states (read here with tomllib, not by shoal).
    pose = tomllib.loads(paper_frame.read_text())["pose"]
    t_true = np.array(pose["translation"])
    t = np.array(result["translation"])
    assert np.linalg.norm(t - t_true) / np.linalg.norm(t_true) < 1e-3
    r = np.array(result["rotation"])
    r_true = np.array(pose["rotation"])
    angle = np.arccos(np.clip((np.trace(r_true.T @ r) - 1) / 2, -1, 1))
    assert angle < np.radians(1.0)


def test_estimate_takes_grey_images_and_the_paper_mode(paper_frame):
    image = shoal.render(paper_frame)
    grey = image.max(axis=2)
    result = shoal.estimate(grey, paper_frame, mode="paper")
    assert set(result) >= {"ok"}
    if result["ok"]:
        assert abs(result["translation"][2] - 10.0) < 0.5


def test_render_seeds(paper_frame):
    a = shoal.render(paper_frame, seed=3)
    b = shoal.render(paper_frame, seed=3)
    c = shoal.render(paper_frame, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)



def test_render_and_estimate_give_what_the_cli_gives(paper_frame, tmp_path):
    """The package runs the CLI's code paths: `shoal render --seed 5` then `shoal estimate` on
    the PNG give the very pose `shoal.estimate(shoal.render(seed=5))` gives, to the last bit
    (a pose that changes with any pixel of the image)."""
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
    out = tmp_path / "frame.png"
    subprocess.run(
        [str(exe), "render", "--config", str(paper_frame), "--seed", "5", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    line = subprocess.run(
        [str(exe), "estimate", "--config", str(paper_frame), str(out)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    cli = json.loads(line)
    py = shoal.estimate(shoal.render(paper_frame, seed=5), paper_frame)
    assert cli["ok"] and py["ok"], (cli, py)
    for key in ("translation", "rotation", "wing_lights_px", "covariance", "beams"):
        assert py[key] == cli[key], key
    assert set(py) == set(cli)


def test_noise_free_render_differs_from_the_noisy_one(paper_frame):
    clean = shoal.render(paper_frame, noise=False)
    assert not np.array_equal(clean, shoal.render(paper_frame, seed=1))
    np.testing.assert_array_equal(clean, shoal.render(paper_frame, seed=2, noise=False))
