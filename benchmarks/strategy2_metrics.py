"""Strategy 2's figures of merit, as quoted in docs/strategies.md.

    python benchmarks/strategy2_metrics.py

The default scenario under both strategies (RMS tool error over the last 5 s, h at 20 s, the time
mean of Ω = ½qᵀq), then the Panda preset under both, Ω its strategy-2 criterion (the rest posture at
the start, each joint weighed by √(M_jj/max M), with its guard at the joint limits), evaluated
along both runs.
"""

from __future__ import annotations

import numpy as np
from environment import environment_line

from nnac.setup.presets import scenario_for
from nnac.setup.scenario import default_scenario


def describe(label: str, log, criterion: np.ndarray) -> None:
    h = "" if log.h is None else f", |h(end)| {np.abs(log.h[-1]).max():.2e}"
    print(f"  {label:<22} RMS last 5 s {log.rms_error() * 1e3:6.2f} mm, mean Ω {criterion.mean():8.3f}, "
          f"max Ω {criterion.max():8.3f}, peak |τ| {np.abs(log.tau).max():5.1f} N·m, "
          f"saturated steps {int(log.saturated.sum())}{h}")  # fmt: skip


def main() -> None:
    print(environment_line(), flush=True)
    base = default_scenario()
    print("planar3r, default scenario (Ω = ½qᵀq):")
    one, two = base.run(), base.with_strategy("augmented").run()
    describe("strategy 1", one, one.omega)
    describe("strategy 2", two, two.omega)
    print(f"  mean Ω lower by {(1 - two.omega.mean() / one.omega.mean()) * 100:.1f} %")
    panda = scenario_for("panda")
    criterion = panda.with_strategy("augmented").prepare().task.criterion
    print(
        "panda, preset scenario (Ω = ½ Σ w_j (q_j − q_start,j)² + guard, w_j = √(M_jj/max M)), "
        "gains auto:"
    )
    for label, kind in (("strategy 1", "cartesian"), ("strategy 2", "augmented")):
        log = panda.with_strategy(kind).run()
        describe(label, log, np.array([criterion.value(q) for q in log.q]))
        print(f"  {'':<22} max |q| {np.abs(log.q).max():.2f} rad")


if __name__ == "__main__":
    main()
