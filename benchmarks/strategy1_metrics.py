"""The default scenario's figures of merit, as quoted in docs/strategies.md.

    python benchmarks/strategy1_metrics.py

Prints the RMS tool error over the last 5 s of 20, 40 and 60 s windows (one 60 s run: a 20 s run is its
prefix, bit for bit), the same with adaptation off, with the control period halved, with the printed
sign of eq. 11, and the growth of ‖θ̂‖ over the last 5 s of 60 s.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from environment import environment_line

from nnac.control.controllers import NeuralGains
from nnac.exceptions import SimulationDivergedError
from nnac.setup.scenario import default_scenario


def rms_between(log, start: float, end: float) -> float:
    mask = (log.t >= start - 1e-12) & (log.t <= end + 1e-12)
    return float(np.sqrt(np.mean(np.sum(log.e[mask] ** 2, axis=1))))


def main() -> None:
    print(environment_line(), flush=True)
    base = default_scenario()
    long = replace(base, duration=60.0).run()
    for end in (20, 40, 60):
        print(
            f"RMS error over [{end - 5}, {end}] s: {rms_between(long, end - 5, end) * 1e3:.2f} mm"
        )
    window = long.window(5.0)
    theta = long.theta_norm[window]
    print(f"‖θ̂‖ over the last 5 s of 60 s: {theta[0]:.2f} → {theta[-1]:.2f} "
          f"({(theta[-1] / theta[0] - 1) * 100:+.2f} %)")  # fmt: skip
    twenty = base.run()
    print(f"20 s run: RMS last 5 s {twenty.rms_error() * 1e3:.3f} mm, mean Ω {twenty.omega.mean():.3f}, "
          f"peak |τ| {np.abs(twenty.tau).max():.1f} N·m")  # fmt: skip
    frozen = replace(base, adaptation=False).run()
    print(f"adaptation off (Γ = 0): {frozen.rms_error() * 1e3:.1f} mm "
          f"({frozen.rms_error() / twenty.rms_error():.0f}× worse)")  # fmt: skip
    finer = replace(base, period=5e-4).run()
    print(f"control period 0.5 ms: {finer.rms_error() * 1e3:.3f} mm "
          f"({(finer.rms_error() / twenty.rms_error() - 1) * 100:+.2f} %)")  # fmt: skip
    try:
        printed = replace(base, gains=NeuralGains(regressor_sign="paper")).run()
        print(f"printed sign σ + σ'a: {printed.rms_error() * 1e3:.2f} mm, "
              f"‖θ̂‖ final {printed.theta_norm[-1]:.2f}")  # fmt: skip
    except SimulationDivergedError as error:
        print(f"printed sign σ + σ'a: {error}")


if __name__ == "__main__":
    main()
