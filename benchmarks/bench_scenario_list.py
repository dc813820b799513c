"""Times `drake-hid list` on a generated file of 200 scenarios (about 80 KB), as a subprocess."""

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

# Shaped like diagrams/scenarios.yaml: the seed's balance, a push, the torque bench.
BALANCE = """\
balance_{k}:
  description: "momentum-based balance {k}, friction {friction}"
  duration_s: {duration}
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks: [!NewtonEuler {{}}, !TorqueLimits {{}}, !Contact {{}}, !CenterOfPressure {{}},
                !Friction {{ coefficient: {friction} }}, !JointAccelerationLimits {{}}]
      - name: motion
        tasks: [!Momentum {{}}, !Posture {{ weight: 0.1 }}, !ForceRegularizer {{ weight: 0.01 }}]
"""
PUSH = """\
push_{k}:
  description: "momentum-based balance, one push of {force} N at the pelvis"
  duration_s: {duration}
  pushes:
    - {{ body: pelvis, start_s: 1.0, duration_s: 0.1, force_W: [{force}, 0.0, 0.0] }}
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks: [!NewtonEuler {{}}, !TorqueLimits {{}}, !Contact {{}},
                !CenterOfPressure {{ frame: ground }},
                !Friction {{ coefficient: 0.8, frame: ground }}, !JointAccelerationLimits {{}}]
      - name: motion
        tasks: [!Momentum {{}}, !Posture {{ weight: 0.1 }}, !ForceRegularizer {{ weight: 0.01 }}]
"""
BENCH = """\
torque_tracking_{k}:
  description: "hydraulic knee, {frequency} Hz / 5 N m sine torque"
  duration_s: 1.0
  actuator: !Hydraulic {{}}
  run: !TorqueBench {{ joint: L_KFE, frequency_hz: {frequency}, amplitude_nm: 5.0 }}
"""


def scenario_file_text(count: int) -> str:
    """`count` scenarios, balance, push and torque bench in turn, each with its own values."""
    parts = []
    for k in range(count):
        template = (BALANCE, PUSH, BENCH)[k % 3]
        parts.append(template.format(k=k, friction=0.5 + 0.001 * k, duration=1.0 + 0.01 * k,
                                     force=10.0 + k, frequency=5.0 + 0.1 * k))
    return "\n".join(parts)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenarios", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "many.yaml"
        path.write_text(scenario_file_text(args.scenarios))
        print(f"{path.stat().st_size / 1e3:.1f} KB, {args.scenarios} scenarios; "
              f"`drake-hid list` {args.repeats} times")
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            listed = subprocess.run([sys.executable, "-m", "drake_hid.cli", "list", str(path)],
                                    capture_output=True, text=True)
            times.append(time.perf_counter() - start)
            if listed.returncode != 0:
                sys.exit(f"drake-hid list failed ({listed.returncode}):\n{listed.stderr[-3000:]}")
            lines = [line for line in listed.stdout.splitlines() if not line.startswith(" ")]
            if len(lines) != args.scenarios:
                sys.exit(f"drake-hid list printed {len(lines)} scenarios, not {args.scenarios}")
        times = np.array(times)
        print(f"drake-hid list: median {np.median(times):.2f} s  "
              f"p99 {np.percentile(times, 99):.2f} s  max {times.max():.2f} s")


if __name__ == "__main__":
    main()
