"""Momentum-based balance with a push at the pelvis, shown in Meshcat (the seed's first experiment)."""

import argparse
import json
import pathlib

from drake_hid import load_scenario, run_scenario

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario_name", default="push_recovery")
    parser.add_argument("--scenario_text", default="{}")
    parser.add_argument("--no-meshcat", action="store_true", help="run headless")
    parser.add_argument("--summary", default="balance_summary.json")
    args = parser.parse_args()
    scenario = load_scenario(SCENARIOS, args.scenario_name, args.scenario_text)
    meshcat = None
    if not args.no_meshcat:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
        print(f"Meshcat: {meshcat.web_url()}")
    result = run_scenario(scenario, meshcat=meshcat, progress=True)
    with open(args.summary, "w") as f:
        json.dump(result.summary, f, indent=2)
    summary = result.summary
    print(f"fell: {summary['fell']}, CoM error max {1e3 * summary['com_error_max_m']:.1f} mm, "
          f"tick median {summary['tick_ms_median']:.3f} ms")
    print(f"summary written to {args.summary}")


if __name__ == "__main__":
    main()
