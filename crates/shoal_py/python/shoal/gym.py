"""Gymnasium environments over shoal's closed loop (pure Python on top of :class:`shoal.Sim`).

Both environments drive one vehicle of a world file with a normalised action, through the same
``Sim.set_controller`` hook a Python controller uses; every other vehicle keeps its built-in
controller. The agent observes only what the vehicle knows — its own navigation and the filtered
estimate of what it watches — never truth; truth is used for the rewards and the termination
only (as the docking and formation metrics use it).

One environment step lasts ``action_period_s`` (default 0.1 s, one camera frame at 10 Hz): the
action is held for the physics steps in it. ``reset(seed=s)`` builds a fresh simulation whose
world seed is drawn from ``s``, so the same seed gives the same episode bit for bit.

Observation (``float32``; zeros where a watched target has no track yet)::

    own navigation (11):  depth m, roll, pitch rad, sin yaw, cos yaw, u, v, w m/s, p, q, r rad/s
    per watched target (13):
        has_track, tracking, lost (0/1),
        position of the target in the body frame (3, m),
        relative velocity (target − own) in the body frame (3, m/s),
        sin and cos of the target's heading relative to the own heading,
        staleness of the track (s), position σ (m)

Action (``Box(-1, 1)``): a torpedo vehicle takes ``[propeller, rudder, stern]``: propeller
``(a + 1) / 2 · max_propeller_rpm``, fins ``a · max_deg``; a fully actuated vehicle one value per
thruster, ``a · max_thrusters_rpm``.
"""

from __future__ import annotations

import math
import os
from typing import Any, Dict, List, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import Sim

__all__ = ["DockingEnv", "FormationEnv"]

NAV_SIZE = 11
TRACK_SIZE = 13


def _body_from_nav(q: List[float]) -> np.ndarray:
    """Rotation matrix body-from-NED of the attitude quaternion ``[w, x, y, z]`` (nav-from-body)."""
    w, x, y, z = q
    nav_from_body = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return nav_from_body.T


def _nav_features(nav: Optional[Dict[str, Any]]) -> List[float]:
    if nav is None:
        return [0.0] * NAV_SIZE
    u, v, w = nav["velocity_body"]
    p, q, r = nav["angular_velocity_body"]
    return [
        nav["depth"],
        nav["roll"],
        nav["pitch"],
        math.sin(nav["yaw"]),
        math.cos(nav["yaw"]),
        u,
        v,
        w,
        p,
        q,
        r,
    ]


def _track_features(nav: Optional[Dict[str, Any]], track: Optional[Dict[str, Any]]) -> List[float]:
    if nav is None or track is None:
        return [0.0] * TRACK_SIZE
    body_from_nav = _body_from_nav(nav["attitude"])
    rel_v = body_from_nav @ np.asarray(track["relative_velocity"], dtype=np.float64)
    dyaw = track["target_yaw"] - nav["yaw"]
    return [
        1.0,
        1.0 if track["state"] == "tracking" else 0.0,
        1.0 if track["state"] == "lost" else 0.0,
        *track["position_body"],
        *rel_v.tolist(),
        math.sin(dyaw),
        math.cos(dyaw),
        track["staleness"],
        track["position_sigma"],
    ]


def _features(obs: Dict[str, Any]) -> np.ndarray:
    nav = obs["nav"]
    values = _nav_features(nav)
    for w in obs["watched"]:
        values += _track_features(nav, w["track"])
    out = np.asarray(values, dtype=np.float64)
    out[~np.isfinite(out)] = 0.0
    return out.astype(np.float32)


class _VehicleEnv(gym.Env):
    """Shared machinery: one controlled vehicle, a held action, fresh simulation per reset."""

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        probe: Sim,
        world_path: os.PathLike,
        vehicle: str,
        randomize: bool,
        action_period_s: float,
        max_episode_s: Optional[float],
    ) -> None:
        """``probe``: a simulation of the world, built once by the subclass (which reads the
        roles from it), for the actuators, the step and what the vehicle watches."""
        super().__init__()
        self.world_path = os.fspath(world_path)
        self.vehicle = vehicle
        self.randomize = randomize
        self.max_episode_s = max_episode_s
        if vehicle not in probe.vehicles:
            raise ValueError(f"{self.world_path}: no vehicle `{vehicle}`; it has {probe.vehicles}")
        self._layout = probe.actuators(vehicle)
        self._steps_per_action = max(1, round(action_period_s / probe.dt))
        self.action_period_s = self._steps_per_action * probe.dt
        self._watched = len(probe.observation(vehicle)["watched"])
        if self._layout["kind"] == "torpedo":
            n_act = 3
        else:
            n_act = len(self._layout["thrusters"])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        n_obs = NAV_SIZE + TRACK_SIZE * self._watched
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float32)
        self._sim: Optional[Sim] = None
        self._demand: Dict[str, Any] = self._demand_of(np.zeros(n_act, dtype=np.float32))

    def _demand_of(self, action: np.ndarray) -> Dict[str, Any]:
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        lay = self._layout
        if lay["kind"] == "torpedo":
            return {
                "propeller_rpm": float((a[0] + 1.0) / 2.0 * lay["max_propeller_rpm"]),
                "rudder_deg": float(a[1] * lay["max_rudder_deg"]),
                "stern_deg": float(a[2] * lay["max_stern_deg"]),
            }
        return {"thrusters_rpm": [float(x * m) for x, m in zip(a, lay["max_thrusters_rpm"])]}

    def _controller(self, _obs: Dict[str, Any]) -> Dict[str, Any]:
        return self._demand

    @property
    def sim(self) -> Sim:
        """The current episode's simulation (for evaluation: ``env.sim.truth(...)``)."""
        if self._sim is None:
            raise RuntimeError("call reset() first")
        return self._sim

    def _new_sim(self) -> Sim:
        # The world seed comes from the environment's generator: reset(seed=s) is reproducible.
        seed = int(self.np_random.integers(0, 2**63 - 1))
        sim = Sim(self.world_path, seed=seed, randomize=self.randomize, duration_s=self.max_episode_s)
        sim.set_controller(self.vehicle, self._controller)
        return sim

    def _start(self, seed: Optional[int]) -> None:
        """Seed the environment's generator, zero the held action, build the episode's sim."""
        super().reset(seed=seed)
        self._demand = self._demand_of(np.zeros(self.action_space.shape, dtype=np.float32))
        self._sim = self._new_sim()

    def _observe(self) -> np.ndarray:
        return _features(self.sim.observation(self.vehicle))

    def _advance(self, action: np.ndarray) -> None:
        self._demand = self._demand_of(action)
        self.sim.step(self._steps_per_action)


class DockingEnv(_VehicleEnv):
    """Dock a torpedo vehicle into its station on the vision estimate (e.g. ``worlds/docking.toml``).

    Reward per step, from the docking metrics (truth):

    - ``progress_weight`` × the decrease of the nose's distance to the mouth centre (m);
    - ``capture_reward`` (default +100) on the step the station reports capture;
    - ``rim_penalty`` (default −20) when the hull strikes the funnel rim (collision);
    - ``give_up_penalty`` (default −20) when the nose is farther than ``give_up_distance_m``
      from the mouth.

    ``terminated`` on capture, rim strike or give-up; ``truncated`` at the world's duration (or
    ``max_episode_s``). ``info``: ``t``, ``distance_to_mouth_m``, ``lateral_m``, ``captured``,
    ``touched_rim``.
    """

    def __init__(
        self,
        world_path: os.PathLike,
        vehicle: Optional[str] = None,
        *,
        randomize: bool = True,
        action_period_s: float = 0.1,
        max_episode_s: Optional[float] = None,
        give_up_distance_m: float = 30.0,
        progress_weight: float = 1.0,
        capture_reward: float = 100.0,
        rim_penalty: float = -20.0,
        give_up_penalty: float = -20.0,
    ) -> None:
        probe = Sim(world_path, duration_s=max_episode_s)
        if vehicle is None:
            docking = [n for n, r in probe.roles.items() if r == "docking"]
            if not docking:
                raise ValueError(f"{os.fspath(world_path)}: no docking vehicle in this world")
            vehicle = docking[0]
        super().__init__(probe, world_path, vehicle, randomize, action_period_s, max_episode_s)
        self.give_up_distance_m = give_up_distance_m
        self.progress_weight = progress_weight
        self.capture_reward = capture_reward
        self.rim_penalty = rim_penalty
        self.give_up_penalty = give_up_penalty
        self._distance = 0.0

    def _docking_truth(self) -> Dict[str, Any]:
        d = self.sim.truth(self.vehicle)["docking"]
        d["distance_m"] = math.hypot(d["distance_to_mouth_m"], d["lateral_m"])
        return d

    @staticmethod
    def _info(t: float, d: Dict[str, Any]) -> Dict[str, Any]:
        return {
            "t": t,
            "distance_to_mouth_m": d["distance_to_mouth_m"],
            "lateral_m": d["lateral_m"],
            "captured": d["captured"],
            "touched_rim": d["touched_rim"],
        }

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        self._start(seed)
        d = self._docking_truth()
        self._distance = d["distance_m"]
        return self._observe(), self._info(self.sim.time, d)

    def step(self, action: np.ndarray) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        self._advance(action)
        d = self._docking_truth()
        reward = self.progress_weight * (self._distance - d["distance_m"])
        self._distance = d["distance_m"]
        terminated = False
        if d["captured"]:
            reward += self.capture_reward
            terminated = True
        elif d["touched_rim"]:
            reward += self.rim_penalty
            terminated = True
        elif d["distance_m"] > self.give_up_distance_m:
            reward += self.give_up_penalty
            terminated = True
        truncated = not terminated and self.sim.finished
        return self._observe(), float(reward), terminated, truncated, self._info(self.sim.time, d)


class FormationEnv(_VehicleEnv):
    """Fly follower ``follower`` in its formation slot (e.g. ``worlds/formation_line3.toml``,
    ``follower="f1"``); the leader and the other followers keep their built-in controllers.

    Reward per step, from the formation metrics (truth): ``−Σ_links √(e_r² + (bearing_scale_m ·
    e_b)²) · Δt`` with ``e_r`` the range error (m) and ``e_b`` the bearing error (rad) of each
    watched vehicle, and ``collision_penalty`` (default −100) when the follower comes within
    ``collision_distance_m`` of any vehicle.

    ``terminated`` on collision or give-up (a range error beyond ``give_up_range_error_m``);
    ``truncated`` at the world's duration (or ``max_episode_s``). ``info``: ``t``,
    ``range_error_m`` and ``bearing_error_rad`` (lists, one per link), ``min_distance_m``.
    """

    def __init__(
        self,
        world_path: os.PathLike,
        follower: str,
        *,
        randomize: bool = True,
        action_period_s: float = 0.1,
        max_episode_s: Optional[float] = None,
        bearing_scale_m: float = 5.0,
        collision_distance_m: float = 1.0,
        collision_penalty: float = -100.0,
        give_up_range_error_m: float = 30.0,
        give_up_penalty: float = -20.0,
    ) -> None:
        probe = Sim(world_path, duration_s=max_episode_s)
        roles = probe.roles
        if roles.get(follower) != "follower":
            raise ValueError(
                f"{os.fspath(world_path)}: `{follower}` is not a follower; followers: "
                f"{[n for n, r in roles.items() if r == 'follower']}"
            )
        super().__init__(probe, world_path, follower, randomize, action_period_s, max_episode_s)
        self.bearing_scale_m = bearing_scale_m
        self.collision_distance_m = collision_distance_m
        self.collision_penalty = collision_penalty
        self.give_up_range_error_m = give_up_range_error_m
        self.give_up_penalty = give_up_penalty

    def _info(self) -> Dict[str, Any]:
        sim = self.sim
        me = sim.truth(self.vehicle)
        p = np.asarray(me["position"])
        others = [np.asarray(sim.truth(n)["position"]) for n in sim.vehicles if n != self.vehicle]
        return {
            "t": sim.time,
            # None before the first step (no error computed yet).
            "range_error_m": [lk["range_error_m"] for lk in me["links"]],
            "bearing_error_rad": [lk["bearing_error_rad"] for lk in me["links"]],
            "min_distance_m": float(min(np.linalg.norm(p - o) for o in others))
            if others
            else math.inf,
        }

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        self._start(seed)
        return self._observe(), self._info()

    def step(self, action: np.ndarray) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        self._advance(action)
        info = self._info()
        cost = 0.0
        for e_r, e_b in zip(info["range_error_m"], info["bearing_error_rad"]):
            if e_r is not None and e_b is not None:
                cost += math.hypot(e_r, self.bearing_scale_m * e_b)
        reward = -cost * self.action_period_s
        terminated = False
        if info["min_distance_m"] < self.collision_distance_m:
            reward += self.collision_penalty
            terminated = True
        elif any(
            e is not None and abs(e) > self.give_up_range_error_m for e in info["range_error_m"]
        ):
            reward += self.give_up_penalty
            terminated = True
        truncated = not terminated and self.sim.finished
        return self._observe(), float(reward), terminated, truncated, info
