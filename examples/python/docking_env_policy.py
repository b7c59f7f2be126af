"""A policy in shoal's Gymnasium docking environment (`shoal.gym.DockingEnv`).

Run from the repository root after `pip install "./crates/shoal_py[gym]"`:

    python examples/python/docking_env_policy.py [--random] [--seed N] [WORLD]

The default policy is a proportional pursuit of the station on the observation vector (see
`shoal.gym` for its layout): steer the bearing of the estimated station to zero and hold the
vehicle level, at a fixed propeller setting. `--random` samples the action space instead. Each
episode prints its return, why it ended, and the docking figures from `info` (truth, for the
reward only: the policy never sees it).
"""

import argparse
import math
from pathlib import Path

import numpy as np

from shoal.gym import DockingEnv

# Observation indices (shoal.gym: 11 navigation values, then 13 per watched target).
PITCH, HAS_TRACK = 2, 11
POSITION_BODY = slice(14, 17)


def pursuit(obs: np.ndarray) -> np.ndarray:
    """Steer at the station: rudder against its bearing, stern planes against the pitch."""
    throttle = 0.2  # (0.2 + 1) / 2 of the maximum propeller rate: about 1 m/s
    if obs[HAS_TRACK] < 0.5:
        return np.array([throttle, 0.0, 0.0], dtype=np.float32)
    x, y, _ = obs[POSITION_BODY]
    bearing = math.atan2(y, x)  # > 0: station to starboard
    # Positive rudder turns the REMUS 100 to port (its fins' sign), so steer with −bearing.
    rudder = float(np.clip(-3.0 * bearing, -1.0, 1.0))
    stern = float(np.clip(2.0 * obs[PITCH], -1.0, 1.0))
    return np.array([throttle, rudder, stern], dtype=np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("world", nargs="?", default=Path(__file__).parents[2] / "worlds" / "docking.toml")
    parser.add_argument("--random", action="store_true", help="random actions instead of pursuit")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=1)
    args = parser.parse_args()
    env = DockingEnv(args.world)
    env.action_space.seed(args.seed)
    for episode in range(args.episodes):
        obs, info = env.reset(seed=args.seed + episode)
        total, steps = 0.0, 0
        while True:
            action = env.action_space.sample() if args.random else pursuit(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            steps += 1
            if terminated or truncated:
                break
        why = "captured" if info["captured"] else ("rim" if info["touched_rim"] else ("gave up" if terminated else "time"))
        print(
            f"episode {episode}: {steps} steps ({info['t']:.1f} s), return {total:.1f}, ended: {why}, "
            f"nose {info['distance_to_mouth_m']:.2f} m from the mouth, {info['lateral_m']:.2f} m off the axis"
        )


if __name__ == "__main__":
    main()
