"""Type stubs of the extension module ``shoal._shoal`` (the Rust side of the ``shoal`` package).

Use the wrappers in :mod:`shoal` (numpy arrays in and out); these are their building blocks.
"""

from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple

__version__: str

class ShoalError(Exception):
    """Base class of shoal's errors."""

class WorldError(ShoalError):
    """A world or vehicle file is unusable (``file:line: key: message``)."""

class FrameError(ShoalError):
    """A frame file is unusable (``file:line: key: message``)."""

class SimError(ShoalError):
    """The simulation could not be built or stepped, or a controller's answer does not fit."""

class Sim:
    """One closed-loop run of a world file (see :class:`shoal.Sim`)."""

    def __init__(
        self,
        world_path: str,
        seed: Optional[int] = None,
        randomize: bool = False,
        duration_s: Optional[float] = None,
    ) -> None: ...
    def step(self, n: int = 1) -> int: ...
    def run(self) -> Dict[str, Any]: ...
    @property
    def finished(self) -> bool: ...
    @property
    def time(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def duration(self) -> float: ...
    @property
    def vehicles(self) -> List[str]: ...
    @property
    def roles(self) -> List[Tuple[str, str]]: ...
    def observation(self, name: str) -> Dict[str, Any]: ...
    def truth(self, name: str) -> Dict[str, Any]: ...
    def actuators(self, name: str) -> Dict[str, Any]: ...
    def set_controller(
        self, name: str, fun: Callable[[Dict[str, Any]], Mapping[str, Any]]
    ) -> None: ...
    def summary(self) -> Dict[str, Any]: ...
    def trajectory(self) -> Dict[str, List[Any]]: ...

def render(
    frame_path: str, seed: Optional[int] = 0, noise: bool = True
) -> Tuple[bytes, int, int]:
    """Render a frame file's view: ``(rgb bytes, height, width)``."""

def estimate(
    data: bytes,
    height: int,
    width: int,
    channels: int,
    frame_path: str,
    mode: str = "default",
    max_rotation_sigma_deg: float = 3.0,
    max_translation_sigma_pct: float = 1.0,
) -> Dict[str, Any]:
    """Estimate the pattern's pose in an 8-bit image given as bytes (1 or 3 channels)."""
