"""shoal from Python: AUVs guiding each other with vector lights (VIOVG, Optica 2022).

The same Rust crates as the ``shoal`` command line, not a second implementation:

- :class:`Sim` runs a world file's closed loop (physics, cameras rendered and estimated, filters,
  controllers) step by step; :meth:`Sim.set_controller` plugs in a Python controller that sees
  only what the vehicle knows (:meth:`Sim.observation`), never :meth:`Sim.truth`.
- :func:`render` and :func:`estimate` are ``shoal render`` and ``shoal estimate`` on numpy arrays.
- :mod:`shoal.gym` has Gymnasium environments (``DockingEnv``, ``FormationEnv``).

Errors are :class:`WorldError`, :class:`FrameError` and :class:`SimError` (all
:class:`ShoalError`), with the CLI's located messages (``file:line: key: message``).
"""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Union

import numpy as np

from . import _shoal
from ._shoal import FrameError, ShoalError, SimError, WorldError

__all__ = [
    "Sim",
    "render",
    "estimate",
    "ShoalError",
    "WorldError",
    "FrameError",
    "SimError",
    "__version__",
]

__version__: str = _shoal.__version__

PathLike = Union[str, "os.PathLike[str]"]
Observation = Dict[str, Any]
Controller = Callable[[Observation], Mapping[str, Any]]


class Sim:
    """The closed loop of one world file, as ``shoal run WORLD`` runs it.

    ``Sim(world_path, seed=None, randomize=False)``: ``seed`` replaces the world's
    ``simulation.seed`` (sensor and navigation noise); ``randomize`` applies the world's
    ``[monte_carlo]`` variations drawn from the seed (run *i* of ``shoal batch --seed S`` is
    ``seed=S+i, randomize=True``); ``duration_s`` shortens or lengthens the run.

    Raises :class:`WorldError` for an unusable world or vehicle file and :class:`SimError` when
    the loop cannot be built.
    """

    def __init__(
        self,
        world_path: PathLike,
        seed: Optional[int] = None,
        randomize: bool = False,
        duration_s: Optional[float] = None,
    ) -> None:
        self._sim = _shoal.Sim(os.fspath(world_path), seed, randomize, duration_s)

    # --- stepping -------------------------------------------------------------------------
    def step(self, n: int = 1) -> int:
        """Advance up to ``n`` physics steps (fewer when the run ends); return the steps taken.

        An exception raised by a Python controller stops the run and propagates from here with
        its traceback; an error of the simulation raises :class:`SimError`.
        """
        return self._sim.step(int(n))

    def run(self) -> Dict[str, Any]:
        """Step until the run is over and return :meth:`summary`."""
        return self._sim.run()

    @property
    def finished(self) -> bool:
        """Whether the run is over: duration reached, every docking vehicle captured or failed
        (plus one second), or stopped by an error."""
        return self._sim.finished

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return self._sim.time

    @property
    def dt(self) -> float:
        """Physics (and control) step, s."""
        return self._sim.dt

    @property
    def duration(self) -> float:
        """The world's duration, s."""
        return self._sim.duration

    @property
    def vehicles(self) -> List[str]:
        """Vehicle names, in world order."""
        return self._sim.vehicles

    @property
    def roles(self) -> Dict[str, str]:
        """Each vehicle's role: ``open_loop``, ``docking``, ``leader`` or ``follower``."""
        return dict(self._sim.roles)

    # --- what vehicles know, and what is true ----------------------------------------------
    def observation(self, name: str) -> Observation:
        """What closed-loop vehicle ``name`` knows now, never truth.

        Keys: ``t``; ``nav`` (its own navigation at the last control step: ``position`` NED m,
        ``depth``, ``attitude`` quaternion ``[w, x, y, z]``, ``roll``/``pitch``/``yaw`` rad,
        ``velocity_body``, ``angular_velocity_body``, ``water_velocity_body``); ``watched`` (one
        dict per target: ``name``, ``kind``, ``target``, ``track`` — the filter's output with
        ``state``, ``position``/``position_body`` of the target relative to the vehicle,
        ``velocity``, ``relative_velocity``, ``attitude``, ``target_yaw``, ``range``,
        ``bearing_body``, ``position_sigma``, ``covariance_diag``, ``staleness`` — and
        ``last_estimate``, the newest raw estimate delivered after the camera's latency:
        ``stamp``, ``translation``, ``rotation`` of ``camera_from_pattern``); ``mode`` (its phase
        or mode); ``events`` (``contact``, ``captured``); ``command`` (its last demands).
        """
        return self._sim.observation(name)

    def truth(self, name: str) -> Dict[str, Any]:
        """Ground truth of vehicle ``name``: for evaluation and plotting only.

        Keys: ``position``, ``attitude``, ``roll``/``pitch``/``yaw`` (rad), ``nu`` and ``nu_r``
        (body velocity over ground / through the water), ``thrusters_rpm``, ``fins_deg``;
        ``docking`` (docking vehicles: ``outcome``, ``captured``, ``touched_rim``,
        ``distance_to_mouth_m``, ``lateral_m``, ...); ``links`` (followers: ``range_error_m``,
        ``bearing_error_rad`` per watched vehicle, as the formation metrics compute them).
        """
        return self._sim.truth(name)

    def actuators(self, name: str) -> Dict[str, Any]:
        """The actuators a controller of vehicle ``name`` drives and their limits: ``kind``
        ``torpedo`` (``max_propeller_rpm``, ``max_rudder_deg``, ``max_stern_deg``) or
        ``thrusters`` (``thrusters`` names, ``max_thrusters_rpm``)."""
        return self._sim.actuators(name)

    def set_controller(self, name: str, fn: Controller) -> None:
        """Replace the controller of closed-loop vehicle ``name`` by ``fn(observation) -> dict``.

        ``fn`` is called every control step (the physics step) with the dict of
        :meth:`observation` (plus ``dt``; ``last_estimate`` as of the previous step) and returns
        actuator demands: ``{"propeller_rpm", "rudder_deg", "stern_deg"}`` for a torpedo vehicle,
        ``{"thrusters_rpm": [...]}`` (one per thruster) for a fully actuated one, optionally
        ``"mode"`` (e.g. ``"docking_failed"`` to give up). Demands are clamped to the limits of
        :meth:`actuators`. An exception inside ``fn`` stops the run and propagates from
        :meth:`step` / :meth:`run` with its traceback.
        """
        self._sim.set_controller(name, fn)

    # --- results -----------------------------------------------------------------------------
    def summary(self) -> Dict[str, Any]:
        """The content of ``summary.json`` for the run so far (success, reason, metrics, ...)."""
        return self._sim.summary()

    def trajectory(self) -> Dict[str, np.ndarray]:
        """The ``trajectory.csv`` columns as numpy arrays (one row per vehicle per
        ``record_interval_s``): floats (``NaN`` where the CSV cell is empty), strings for
        ``vehicle``, ``phase``, ``track_state`` and ``dock_*``."""
        cols = self._sim.trajectory()
        out: Dict[str, np.ndarray] = {}
        for name, values in cols.items():
            if values and isinstance(values[0], str):
                out[name] = np.array(values, dtype=str)
            else:
                out[name] = np.array(values, dtype=np.float64)
        return out

    def __repr__(self) -> str:
        return f"shoal.Sim(vehicles={self.vehicles}, t={self.time:.2f} s, finished={self.finished})"


def render(frame_path: PathLike, seed: Optional[int] = 0, noise: bool = True) -> np.ndarray:
    """Render the camera view a frame file describes (``shoal render``): an H×W×3 ``uint8``
    array. ``seed`` replaces the ``[sensor]`` noise seed (``None``: the file's); ``noise=False``
    gives the image without shot and read noise (``shoal render --no-noise``). Raises
    :class:`FrameError` for an unusable frame file."""
    data, h, w = _shoal.render(os.fspath(frame_path), seed, bool(noise))
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3).copy()


def estimate(
    image: np.ndarray,
    frame_path: PathLike,
    mode: str = "default",
    max_rotation_sigma_deg: float = 3.0,
    max_translation_sigma_pct: float = 1.0,
) -> Dict[str, Any]:
    """Estimate the pose of the frame file's pattern in ``image`` (``shoal estimate``).

    ``image``: any H×W×3 (RGB) or H×W (grey) ``uint8`` array. ``mode``: ``"default"`` or
    ``"paper"``. In the default mode a pose whose one-sigma rotation or translation uncertainty
    exceeds ``max_rotation_sigma_deg`` (degrees) or ``max_translation_sigma_pct`` (percent of the
    range) is refused, as with the CLI's flags of the same names.

    Returns a dict like one ``shoal estimate`` JSON line (docs/estimate-json.md): ``ok``, and
    either ``rotation`` (3×3 rows) and ``translation`` (m) of ``camera_from_pattern``,
    ``wing_lights_px``, ``reprojection_rms_px``, ``elapsed_ms``, ``beams`` (4, or 3 with one beam
    hidden), ``covariance`` (6×6, rotation then translation) and, from two beams only,
    ``partial == "position"`` (only ``translation`` is an estimate); or ``error``. Raises
    :class:`FrameError` for an unusable frame file, ``TypeError`` for an array that is not
    ``uint8`` and ``ValueError`` for one of the wrong shape or a bad tolerance.
    """
    a = np.asarray(image)
    if a.dtype != np.uint8:
        raise TypeError(f"image: dtype {a.dtype}; give a uint8 array (H×W×3 or H×W)")
    if a.ndim == 3 and a.shape[2] == 3:
        channels = 3
    elif a.ndim == 2:
        channels = 1
    else:
        raise ValueError(f"image: shape {a.shape}; give an H×W×3 or H×W uint8 array")
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"image: shape {a.shape} is empty; give an H×W×3 or H×W uint8 array")
    a = np.ascontiguousarray(a)
    return _shoal.estimate(
        a.tobytes(),
        a.shape[0],
        a.shape[1],
        channels,
        os.fspath(frame_path),
        mode,
        float(max_rotation_sigma_deg),
        float(max_translation_sigma_pct),
    )
