"""The stability map in the terminal: one row per start angle, one column per start stiffness.

The highest angle is at the top, each row labelled in degrees; the stiffness axis is labelled in
kN/m at both ends and the middle. A successful start shows a block whose shade and colour give
the quartile of its recovery among the genome's successful starts (█ fastest … ░ slowest); a
failed start is a grey ``·``. A legend gives each quartile's range of recovery and its count.
"""

import numpy as np
from rich.console import Group
from rich.text import Text

import sim

GLYPHS = ("█", "▓", "▒", "░")  # recovery quartiles, fastest first
STYLES = ("bold bright_green", "green", "yellow", "red")
FAIL_GLYPH = "·"
FAIL_STYLE = "grey50"
AXIS_STYLE = "dim"


def recovery_bins(success: np.ndarray, recovery: np.ndarray) -> np.ndarray:
    """Quartile (0 = fastest … 3) of each start's recovery among the successful starts; -1 = failed.

    Same shape as the inputs. Quartile edges are those of the successful starts' recoveries, a
    value on an edge belonging to the faster quartile, so equal recoveries share one quartile.
    """
    bins = np.full(success.shape, -1, dtype=int)
    if success.any():
        edges = np.quantile(recovery[success], [0.25, 0.5, 0.75])
        bins[success] = np.searchsorted(edges, recovery[success], side="left")
    return bins


def angle_labels(grid: sim.Grid) -> list[str]:
    """Row labels, highest angle first, right-aligned to one width: ``'90.0°'`` …"""
    labels = [f"{a:.1f}°" for a in grid.angles.values()[::-1]]
    width = max(len(s) for s in labels)
    return [s.rjust(width) for s in labels]


def stiffness_axis(grid: sim.Grid, cell_width: int) -> str:
    """Column labels in kN/m at the first, middle and last column (the middle when it fits)."""
    values = grid.stiffness.values()
    count = len(values)
    width = count * cell_width
    line = [" "] * width

    def place(text: str, start: int) -> bool:
        start = max(0, min(start, width - len(text)))
        span = range(max(0, start - 1), min(width, start + len(text) + 1))
        if any(line[i] != " " for i in span):
            return False
        line[start : start + len(text)] = text
        return True

    first, last = _kilo(values[0]), _kilo(values[-1])
    place(first, 0)
    if count > 1:
        place(last, width - len(last))
    if count > 2:
        mid = (count - 1) // 2
        text = _kilo(values[mid])
        place(text, mid * cell_width + cell_width // 2 - len(text) // 2)
    return "".join(line).rstrip()


def _kilo(newtons_per_metre: float) -> str:
    """N/m as kN/m to three significant digits: ``'2'``, ``'39.7'``, ``'80'``."""
    return f"{newtons_per_metre / 1000:.3g}"


def cell_width_for(console_width: int, grid: sim.Grid) -> int:
    """2 characters per cell (roughly square cells) when the map fits the console, else 1."""
    label_width = len(angle_labels(grid)[0]) + 1
    return 2 if label_width + 2 * grid.stiffness.count <= console_width else 1


def _format_recovery(value: float) -> str:
    return f"{value:g}" if float(value).is_integer() else f"{value:.2f}"


def legend(success: np.ndarray, recovery: np.ndarray, unit: str, *, width: int = 80) -> Group:
    """Each non-empty recovery quartile's glyph, range and count, then the failures.

    The items are packed into lines of at most ``width`` characters, never split.
    """
    bins = recovery_bins(success, recovery)
    items = [Text("recovery (fast → slow):")]
    for q, (glyph, style) in enumerate(zip(GLYPHS, STYLES, strict=True)):
        values = recovery[bins == q]
        if values.size == 0:
            continue
        lo, hi = _format_recovery(values.min()), _format_recovery(values.max())
        span = lo if lo == hi else f"{lo}–{hi}"
        label = unit.removesuffix("s") if span == "1" and unit == "episodes" else unit
        items.append(Text(glyph, style=style) + Text(f" {span} {label} ({values.size:,})"))
    items.append(Text(FAIL_GLYPH, style=FAIL_STYLE) + Text(f" failed ({int((~success).sum()):,})"))
    lines = [items[0]]
    for item in items[1:]:
        gap = " " if len(lines) == 1 and lines[0] is items[0] else "   "
        if lines[-1].cell_len + len(gap) + item.cell_len <= width:
            lines[-1] = lines[-1] + Text(gap) + item
        else:
            lines.append(item)
    return Group(*lines)


def stability_map(
    success: np.ndarray, recovery: np.ndarray, grid: sim.Grid, *, cell_width: int = 1
) -> Group:
    """The map of one genome: ``success`` and ``recovery`` of shape (A, K), angle-major.

    Lines: an ``α₀`` caption, A rows (highest angle first) and the stiffness axis. Print it
    with ``soft_wrap=True`` so that a map wider than the console is not folded; the
    :func:`legend` goes below it.
    """
    bins = recovery_bins(success, recovery)
    labels = angle_labels(grid)
    pad = " " * (len(labels[0]) + 1)
    lines = [Text(f"{'α₀'.rjust(len(labels[0]))}", style=AXIS_STYLE)]
    for label, row in zip(labels, bins[::-1], strict=True):
        line = Text(label + " ", style=AXIS_STYLE)
        for q in row:
            if q < 0:
                line.append(FAIL_GLYPH.ljust(cell_width), style=FAIL_STYLE)
            else:
                line.append(GLYPHS[q] * cell_width, style=STYLES[q])
        lines.append(line)
    lines.append(Text(pad + stiffness_axis(grid, cell_width) + "   k₀ (kN/m)", style=AXIS_STYLE))
    return Group(*lines)
