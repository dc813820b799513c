"""Wall time of a headless momentum_balance run with and without the Meshcat overlays.

Three configurations, run alternately `--repeats` times each in this one process (so that load
drift on a shared machine hits them alike):

- headless: no Meshcat at all;
- meshcat: Meshcat and MeshcatVisualizer (no browser connected), every overlay off;
- overlays: the same plus every BalanceOverlay overlay on (the default VisualizationConfig).

Prints median / p99 / max wall time of `AdvanceTo` per configuration, the ratios of the medians,
and the overlays' own publish time as a share of the run (measured inside the system).
Target: overlays cost at most 20 % (overlays / meshcat <= 1.20).

    python benchmarks/bench_overlays.py [--duration 2] [--repeats 5]
"""

import argparse
import pathlib

import numpy as np

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
from drake_hid.viz.meshcat_host import start_meshcat
from drake_hid.viz.overlays import OVERLAY_ROOT, VisualizationConfig

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"


def stats(values):
    values = np.asarray(values)
    return (f"median {np.median(values):7.3f} s   p99 {np.percentile(values, 99):7.3f} s   "
            f"max {np.max(values):7.3f} s")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    # No browser connects: localhost, and an ephemeral port.
    meshcat = start_meshcat(port=0)
    off = ", ".join(f"{name}: false" for name in VisualizationConfig.OVERLAYS)
    scenarios = {
        "headless": (load_scenario(SCENARIOS, "momentum_balance"), None),
        "meshcat": (load_scenario(SCENARIOS, "momentum_balance",
                                  f"{{visualization: {{{off}}}}}"), meshcat),
        "overlays": (load_scenario(SCENARIOS, "momentum_balance"), meshcat),
    }
    walls = {name: [] for name in scenarios}
    publish_share = []
    for _ in range(args.repeats):
        for name, (scenario, mc) in scenarios.items():
            if mc is not None:
                mc.Delete()
                mc.Delete(OVERLAY_ROOT)
            built = build_diagram(scenario, meshcat=mc)
            result = run_scenario(scenario, duration_s=args.duration, built=built)
            wall = result.summary["wall_time_s"]
            walls[name].append(wall)
            overlay = built.extras.get("overlays")
            if overlay is not None:
                publish_share.append(overlay.publish_seconds / wall)
    print(f"momentum_balance, {args.duration:g} s simulated, {args.repeats} runs each")
    for name, values in walls.items():
        print(f"  {name:<9} {stats(values)}")
    median = {name: float(np.median(values)) for name, values in walls.items()}
    print(f"  ratio overlays / meshcat  = {median['overlays'] / median['meshcat']:.3f} "
          f"(target <= 1.20)")
    print(f"  ratio overlays / headless = {median['overlays'] / median['headless']:.3f}")
    print(f"  ratio meshcat / headless  = {median['meshcat'] / median['headless']:.3f}")
    print(f"  overlay publish time: median {100 * np.median(publish_share):.2f} % of the run, "
          f"max {100 * np.max(publish_share):.2f} %")


if __name__ == "__main__":
    main()
