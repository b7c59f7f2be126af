"""Paths of the repository's worlds and frame files, for the tests of the `shoal` package."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def docking_world() -> Path:
    return ROOT / "worlds" / "docking.toml"


@pytest.fixture(scope="session")
def formation_world() -> Path:
    return ROOT / "worlds" / "formation_line3.toml"


@pytest.fixture(scope="session")
def paper_frame() -> Path:
    return ROOT / "examples" / "frames" / "paper_10m.toml"

# The tests drive the README's example controller (examples/python/python_controller.py).
import sys  # noqa: E402

sys.path.insert(0, str(ROOT / "examples" / "python"))
