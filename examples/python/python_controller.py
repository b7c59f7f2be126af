"""Dock a REMUS 100 with a controller written in Python (`worlds/docking.toml`).

Run from the repository root after `pip install ./crates/shoal_py`:

    python examples/python/python_controller.py [WORLD]

`PdDocking` is a PD docking controller on the vehicle's filtered track of the station.

It sees only the observation (own navigation, the estimator's filtered track), never truth. It
flies line-of-sight guidance onto the station's axis (aim point `lookahead_m` ahead of the
nose's projection on the axis, as in Fossen 2011, §10.3) with PD loops on heading and pitch in
the REMUS 100 autopilot's gains and signs (shoal_control's `TorpedoParams::remus100`: a
positive rudder makes a negative yaw moment, a positive stern plane a nose-down moment).

Station geometry the vehicle knows like the built-in controller does (its `mouth_in_station`):
the mouth centre is `mouth_x` ahead of the station origin along the station's +x axis, which
points out of the mouth. The capture point is the nose, `nose_x` ahead of the body origin.
"""

import math

import numpy as np


def rotation(q):
    """Rotation matrix of a quaternion [w, x, y, z]."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class PdDocking:
    def __init__(
        self,
        mouth_x=1.1015,
        nose_x=0.611,
        lookahead_m=4.0,
        near_m=3.0,
        far_rpm=1000.0,
        near_rpm=800.0,
        kp_heading=1.2,
        kd_heading=0.9,
        kp_pitch=1.5,
        kd_pitch=1.0,
        max_pitch_rad=math.radians(20.0),
        max_fin_deg=13.6,
    ):
        self.mouth_x = mouth_x
        self.nose_x = nose_x
        self.lookahead_m = lookahead_m
        self.near_m = near_m
        self.far_rpm = far_rpm
        self.near_rpm = near_rpm
        self.kp_heading = kp_heading
        self.kd_heading = kd_heading
        self.kp_pitch = kp_pitch
        self.kd_pitch = kd_pitch
        self.max_pitch_rad = max_pitch_rad
        self.max_fin_deg = max_fin_deg
        self.calls = 0

    def __call__(self, obs):
        self.calls += 1
        nav = obs["nav"]
        track = obs["watched"][0]["track"]
        yaw, pitch = nav["yaw"], nav["pitch"]
        p, q, r = nav["angular_velocity_body"]
        if track is None:
            # Not seen yet: hold heading and depth.
            yaw_d, pitch_d, rpm = yaw, 0.0, self.far_rpm
        else:
            station = np.asarray(track["position"])  # station origin relative to us, NED
            nav_from_station = rotation(track["attitude"])
            axis = nav_from_station[:, 0]  # out of the mouth
            mouth = station + self.mouth_x * axis
            nose = rotation(nav["attitude"]) @ np.array([self.nose_x, 0.0, 0.0])
            along = float((nose - mouth) @ axis)  # > 0: outside the mouth
            aim = mouth + axis * (along - self.lookahead_m)
            d = aim - nose
            yaw_d = math.atan2(d[1], d[0])
            pitch_d = math.atan2(-d[2], math.hypot(d[0], d[1]))
            rpm = self.near_rpm if along < self.near_m else self.far_rpm
        pitch_d = max(-self.max_pitch_rad, min(self.max_pitch_rad, pitch_d))
        n = self.kp_heading * wrap(yaw_d - yaw) - self.kd_heading * r
        m = self.kp_pitch * wrap(pitch_d - pitch) - self.kd_pitch * q
        clamp = lambda x: max(-self.max_fin_deg, min(self.max_fin_deg, x))  # noqa: E731
        return {
            "propeller_rpm": rpm,
            "rudder_deg": clamp(-math.degrees(n)),
            "stern_deg": clamp(-math.degrees(m)),
        }


def main():
    import sys
    import time
    from pathlib import Path

    import shoal

    world = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parents[2] / "worlds" / "docking.toml"
    for label, controller in (("built-in", None), ("python PD", PdDocking())):
        sim = shoal.Sim(world)
        if controller is not None:
            sim.set_controller("remus", controller)
        start = time.perf_counter()
        summary = sim.run()
        wall = time.perf_counter() - start
        dock = sim.truth("remus")["docking"]
        print(
            f"{label:>9}: {summary['reason']}; captured {dock['captured']} at "
            f"{dock['captured_at']} s, lateral error at the mouth "
            f"{summary['lateral_error_at_mouth_m']} m, wall {wall:.2f} s"
        )


if __name__ == "__main__":
    main()
