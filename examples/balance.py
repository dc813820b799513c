"""Momentum-based balance with a push at the pelvis, shown in Meshcat (the seed's first experiment)."""

import argparse
import json
import pathlib

from drake_hid import load_scenario, run_scenario
from drake_hid.sim import experiments
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import Balance

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario_name", default="push_recovery")
    parser.add_argument("--scenario_text", default="{}")
    experiments.add_meshcat_arguments(parser, "run headless")
    parser.add_argument("--summary", default="balance_summary.json")
    args = parser.parse_args()
    scenario = load_scenario(SCENARIOS, args.scenario_name, args.scenario_text)
    if not isinstance(scenario.run, Balance):
        raise SystemExit(f"{args.scenario_name!r} is the torque bench, not a balance run: use "
                         f"drake-hid run diagrams/scenarios.yaml --scenario_name "
                         f"{args.scenario_name}, or examples/torque_tracking.py for its plot")
    meshcat = experiments.start_meshcat(args.no_meshcat, args.meshcat_host)
    built = None if meshcat is None else build_diagram(scenario, meshcat=meshcat, record=True)
    # With Meshcat: at real time, drawn as it goes and recorded for replay.
    result = run_scenario(scenario, meshcat=meshcat, progress=True, built=built,
                          realtime_rate=None if meshcat is None else 1.0, live_view=True)
    with open(args.summary, "w") as f:
        json.dump(result.summary, f, indent=2)
    summary = result.summary
    print(f"fell: {summary['fell']}, CoM error max {1e3 * summary['com_error_max_m']:.1f} mm, "
          f"tick median {summary['tick_ms_median']:.3f} ms")
    print(f"summary written to {args.summary}")
    experiments.finish_meshcat(meshcat)


if __name__ == "__main__":
    main()
