"""What a Python controller costs: `worlds/docking.toml` with the built-in controller and with
the PD controller of `examples/python/python_controller.py`, `REPEATS` times each.

    python crates/shoal_py/benches/python_controller.py [REPEATS]

Prints, per controller, the best wall time, the simulated time, the wall time per simulated
second, and the control stage's time per physics step (filters plus controller; for the Python
controller this includes building the observation dict, the call and reading the answer). The
two controllers fly different paths (the run ends one second after capture), so the figure to
compare is the wall time per simulated second, and the control stage's share of it.
"""

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "examples" / "python"))

import shoal  # noqa: E402
from python_controller import PdDocking  # noqa: E402


def run(python: bool):
    sim = shoal.Sim(ROOT / "worlds" / "docking.toml")
    if python:
        sim.set_controller("remus", PdDocking())
    start = time.perf_counter()
    summary = sim.run()
    wall = time.perf_counter() - start
    steps = round(sim.time / sim.dt)
    return wall, sim.time, summary["time_s"]["control"] / steps, summary["success"]


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    results = {}
    for label, python in (("built-in", False), ("python", True)):
        best = min((run(python) for _ in range(repeats)), key=lambda r: r[0] / r[1])
        results[label] = best
        wall, simulated, control, ok = best
        print(
            f"{label:>8}: wall {wall:.3f} s for {simulated:.2f} s simulated "
            f"({wall / simulated:.4f} s per simulated s), control {control * 1e6:.1f} µs/step, "
            f"success {ok}"
        )
    b, p = results["built-in"], results["python"]
    print(f"python / built-in, wall per simulated second: {(p[0] / p[1]) / (b[0] / b[1]):.4f}")


if __name__ == "__main__":
    main()
