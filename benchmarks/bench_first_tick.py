"""What a fresh process pays before its loop runs at speed (a benchmark, not a test).

Each sample is a new Python process that imports drake_hid, builds `push_recovery` of
`diagrams/experiments.yaml` (capture planner on; its push at 1 s makes the first QP ticks) and
simulates its first 1.2 s. It reports the build's time, the first control tick (the
initialisation tick at t = 0) and the slowest tick after it, from the controller's own
diagnostics. `preloaded` is the package as it is (`build_diagram` loads the kernels' cached code,
`drake_hid.compiled.load_cached_kernels`); `on first call` replaces that step by nothing in the
child, so that each kernel loads on its first call. `planar derived` is `preloaded` with an
empty cache of generated source (DRAKE_HID_CACHE_DIR a new temporary directory), so that the
build derives the capture planner's planar model with sympy as a machine's first process does
(`drake_hid.compiled.generated_sources`). The modes alternate process by process.

    python benchmarks/bench_first_tick.py [--processes 4] [--loop ideal|seed]

Prints median, p99 and max over the processes of each figure, per mode. Numba's disk cache must
hold the kernels already (run any scenario once before): the benchmark measures loading, not
compiling.
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
CHILD = """
import json, pathlib, sys, time
start = time.perf_counter()
import drake_hid.sim.builder as builder
if sys.argv[1] == "first_call":
    builder.load_cached_kernels = lambda: 0
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
imported = time.perf_counter()
scenario = load_scenario(pathlib.Path(sys.argv[2]), "push_recovery", sys.argv[3])
built = builder.build_diagram(scenario)
finished = time.perf_counter()
result = run_scenario(scenario, built=built, duration_s=1.2)
diagnostics = result.logs["diagnostics"]
total = built.controller.diagnostics_layout.timing.stop - 1
print(json.dumps({"import_s": imported - start, "build_s": finished - imported,
                  "first_tick_ms": 1e3 * float(diagnostics[0, total]),
                  "slowest_later_tick_ms": 1e3 * float(diagnostics[1:, total].max()),
                  "wall_s": result.summary["wall_time_s"]}))
"""
MODES = {"preloaded": "preloaded", "on first call": "first_call", "planar derived": "preloaded"}
FIGURES = ("import_s", "build_s", "first_tick_ms", "slowest_later_tick_ms", "wall_s")


def sample(mode: str, overrides: str) -> dict:
    with tempfile.TemporaryDirectory() as empty_cache:
        env = dict(os.environ)
        if mode == "planar derived":
            env["DRAKE_HID_CACHE_DIR"] = empty_cache
        completed = subprocess.run(
            [sys.executable, "-c", CHILD, MODES[mode], str(ROOT / "diagrams" / "experiments.yaml"),
             overrides], capture_output=True, text=True, check=True, cwd=ROOT, env=env)
    return json.loads(completed.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--processes", type=int, default=4, help="processes per mode")
    parser.add_argument("--loop", choices=("ideal", "seed"), default="ideal")
    args = parser.parse_args()
    overrides = "{loop: seed}" if args.loop == "seed" else "{}"
    sample("preloaded", overrides)      # fills numba's cache if it is empty
    samples = {mode: [] for mode in MODES}
    for _ in range(args.processes):
        for mode in MODES:
            samples[mode].append(sample(mode, overrides))
    print(f"push_recovery ({args.loop} loop), {args.processes} fresh processes per mode, "
          "alternated (median / p99 / max):")
    for figure in FIGURES:
        cells = []
        for mode in MODES:
            values = np.array([s[figure] for s in samples[mode]])
            cells.append(f"{mode} {np.median(values):8.3f} / {np.percentile(values, 99):8.3f} / "
                         f"{values.max():8.3f}")
        print(f"  {figure:22s} " + "   ".join(cells))
    median = {mode: {figure: np.median([s[figure] for s in samples[mode]]) for figure in FIGURES}
              for mode in MODES}
    print(f"  first tick, on first call / preloaded: "
          f"{median['on first call']['first_tick_ms'] / median['preloaded']['first_tick_ms']:.1f}x")
    print(f"  build, planar derived / preloaded: "
          f"{median['planar derived']['build_s'] / median['preloaded']['build_s']:.1f}x")


if __name__ == "__main__":
    main()
