"""A heat map of a sweep's results over two of its columns: survival (`--value fell`) or any
numeric summary entry (`pushes.0.com_excursion_m`), one cell per pair of values, over the runs
that share them (e.g. the samples of a robustness map); `drake-hid sweep-plot`.
"""

from __future__ import annotations

import json
import math
import pathlib
import re
import statistics
from dataclasses import dataclass, field

import numpy as np

from drake_hid.errors import SweepError
from drake_hid.sweep.results import EXECUTION_COLUMNS, read_csv
from drake_hid.viz.plotting import pyplot, save_figure

STATISTICS = {"mean": statistics.fmean, "median": statistics.median, "min": min, "max": max}


@dataclass
class Cell:
    """The runs at one (x, y): their statistic of the value (the survival fraction for
    `fell`), how many ran to the end and how many raised."""

    x: object
    y: object
    value: float | None
    runs: int
    errors: int


@dataclass
class HeatMap:
    x: str
    y: str
    value: str
    stat: str
    x_values: list
    y_values: list
    cells: list = field(default_factory=list)

    @property
    def label(self) -> str:
        return "survival fraction" if self.value == "fell" else f"{self.stat} of {self.value}"

    def cell(self, x, y) -> Cell:
        return next(c for c in self.cells if c.x == x and c.y == y)

    def table(self) -> str:
        """The map as text: a row per y, a column per x."""
        width = max(10, *(len(str(x)) for x in self.x_values))
        lines = [f"{self.label} ({self.y} down, {self.x} across)",
                 f"{'':>14} " + " ".join(f"{str(x):>{width}}" for x in self.x_values)]
        for y in self.y_values:
            cells = [self.cell(x, y) for x in self.x_values]
            lines.append(f"{str(y):>14} " + " ".join(
                f"{_number(c.value):>{width}}" for c in cells))
        return "\n".join(lines)


def _number(value) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}"


def _ordered(values) -> list:
    """Numbers in ascending order; anything else in the order of first appearance (the run
    order: the sweep file's)."""
    unique = list(dict.fromkeys(values))
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in unique):
        return sorted(unique)
    return unique


def heat_map(rows, x: str, y: str, value: str = "fell", stat: str = "mean") -> HeatMap:
    """The cells of the map (see the module's docstring) from results rows (`read_csv`).

    Raises:
        SweepError: a column is not in the results, or the value is not numeric.
    """
    if not rows:
        raise SweepError("the results have no rows")
    if stat not in STATISTICS:
        raise SweepError(f"--stat must be one of {list(STATISTICS)}, got {stat!r}")
    columns = list(rows[0])
    for flag, name in (("--x", x), ("--y", y), ("--value", value)):
        if name not in columns:
            valid = [c for c in columns if c not in EXECUTION_COLUMNS
                     and not c.startswith("timing.")]
            raise SweepError(f"{flag} {name!r} is not a column of the results; columns: "
                             f"{valid[:60]}{' ...' if len(valid) > 60 else ''}")
    heat = HeatMap(x=x, y=y, value=value, stat=stat, x_values=_ordered(r[x] for r in rows),
                   y_values=_ordered(r[y] for r in rows))
    for yv in heat.y_values:
        for xv in heat.x_values:
            here = [r for r in rows if r[x] == xv and r[y] == yv]
            finished = [r for r in here if not r.get("error")]
            samples = [r[value] for r in finished if r[value] is not None]
            if value == "fell":
                samples = [0.0 if fell else 1.0 for fell in samples]
            for sample in samples:
                if isinstance(sample, bool) or not isinstance(sample, (int, float)):
                    raise SweepError(f"--value {value!r} must be a numeric column (or fell), "
                                     f"got {sample!r}")
            samples = [s for s in samples if not math.isnan(s)]
            heat.cells.append(Cell(x=xv, y=yv, value=float(STATISTICS[stat](samples))
                                   if samples else None,
                                   runs=len(finished), errors=len(here) - len(finished)))
    return heat


def plot_heat_map(heat: HeatMap, out, title: str = "") -> pathlib.Path:
    """Draws the map as a PNG (cells annotated with their value and run count)."""
    plt = pyplot()
    grid = np.array([[np.nan if heat.cell(x, y).value is None else heat.cell(x, y).value
                      for x in heat.x_values] for y in heat.y_values])
    fig, ax = plt.subplots(figsize=(max(5.0, 1.2 * len(heat.x_values) + 2.5),
                                    max(3.0, 0.7 * len(heat.y_values) + 2.0)))
    survival = heat.value == "fell"
    image = ax.imshow(grid, cmap="RdYlGn" if survival else "viridis", aspect="auto",
                      vmin=0.0 if survival else None, vmax=1.0 if survival else None)
    fig.colorbar(image, ax=ax, label=heat.label)
    ax.set_xticks(range(len(heat.x_values)), [str(v) for v in heat.x_values], rotation=30,
                  ha="right")
    ax.set_yticks(range(len(heat.y_values)), [str(v) for v in heat.y_values])
    ax.set_xlabel(heat.x)
    ax.set_ylabel(heat.y)
    for i, y in enumerate(heat.y_values):
        for j, x in enumerate(heat.x_values):
            cell = heat.cell(x, y)
            text = f"{_number(cell.value)}\n{cell.runs} runs" + (
                f", {cell.errors} errors" if cell.errors else "")
            ax.text(j, i, text, ha="center", va="center", fontsize=8,
                    color="black" if survival else "white")
    ax.set_title(title or f"{heat.label} over {heat.x} x {heat.y}")
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, out)


def default_output(results_csv, heat: HeatMap) -> pathlib.Path:
    """Beside the CSV: map_<value>_<x>_<y>.png."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"map_{heat.value}_{heat.x}_{heat.y}")
    return pathlib.Path(results_csv).parent / f"{stem}.png"


def write_heat_map(results_csv, x: str, y: str, value: str = "fell", stat: str = "mean",
                   out=None, title: str = "") -> tuple:
    """Reads the results, draws the map and writes its cells as JSON beside the PNG.

    Returns:
        (HeatMap, PNG path, JSON path).
    """
    heat = heat_map(read_csv(results_csv), x, y, value, stat)
    out = pathlib.Path(out) if out else default_output(results_csv, heat)
    if out.suffix.lower() != ".png":
        raise SweepError(f"--out must be a .png file, got {str(out)!r}")
    png = plot_heat_map(heat, out, title)
    cells = out.with_suffix(".json")
    cells.write_text(json.dumps({
        "results": str(results_csv), "x": heat.x, "y": heat.y, "value": heat.value,
        "stat": heat.stat, "label": heat.label,
        "cells": [vars(cell) for cell in heat.cells]}, indent=1))
    return heat, png, cells
