"""Phase I reports: the Table-I-style table (Markdown + CSV) and Figure-5-style plots of the
initial and final hand speeds of every primitive's segments (PNG, matplotlib Agg)."""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

from affordance_ros.core.perception.tactile import TouchState
from affordance_ros.core.phase1.discovery import (
    DIRECTION_NAMES,
    TOUCH_NAMES,
    DiscoveryConfig,
    ExecutionSeries,
    Primitive,
    segment_execution,
    table_report,
)


def primitive_segments(executions: list[ExecutionSeries], primitives: list[Primitive],
                       config: DiscoveryConfig | None = None) -> dict[str, list]:
    """Segments of each primitive (by name), recomputed from the executions."""
    by_key = {(p.hand_state, p.initial_touch, p.final_touch, p.reflex, p.direction): p.name
              for p in primitives}
    out: dict[str, list] = defaultdict(list)
    for ex in executions:
        for seg in segment_execution(ex, config):
            if seg.direction == 0:
                continue
            key = (seg.hand_state, TOUCH_NAMES[TouchState(int(seg.initial_touch))],
                   TOUCH_NAMES[TouchState(int(seg.final_touch))], seg.reflex,
                   DIRECTION_NAMES[seg.direction])
            if key in by_key:
                out[by_key[key]].append(seg)
    return out


def write_table_csv(primitives: list[Primitive], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["name", "label", "hand", "initial_touch", "final_touch", "reflex",
                    "direction", "initial_speed_q1", "initial_speed_q3", "final_speed_q1",
                    "final_speed_q3", "parent_speed_q1", "parent_speed_median",
                    "parent_speed_q3", "segments", "executions"])
        for p in primitives:
            w.writerow([p.name, p.label, p.hand_state, p.initial_touch, p.final_touch,
                        int(p.reflex), p.direction, *(f"{v:.4f}" for v in (
                            *p.initial_velocity, *p.final_velocity, p.parent_speed[0],
                            p.parent_speed_median, p.parent_speed[1])),
                        p.segment_count, p.execution_count])


def plot_speed_distributions(primitives: list[Primitive], segments: dict[str, list],
                             hand_state: str, path: Path, title: str = "") -> bool:
    """Figure 5: per primitive, the distributions of its segments' initial and final hand
    speeds, with the Q1-Q3 range of the descriptor shaded. False if nothing to plot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prims = [p for p in primitives if p.hand_state == hand_state and segments.get(p.name)]
    if not prims:
        return False
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.45 * len(prims) + 1.6), sharey=True)
    labels = [f"{p.label or '-'}  {p.signature} {'R' if p.reflex else 'noR'} "
              f"{'->obj' if p.direction == 'towards_object' else '->self'}" for p in prims]
    for ax, which, name in ((axes[0], "initial_speed", "initial"),
                            (axes[1], "final_speed", "final")):
        data = [np.array([getattr(s, which) for s in segments[p.name]]) for p in prims]
        ax.boxplot(data, orientation="horizontal", widths=0.6, showfliers=True,
                   flierprops={"markersize": 2})
        for k, (p, d) in enumerate(zip(prims, data), start=1):
            q = p.initial_velocity if name == "initial" else p.final_velocity
            ax.fill_betweenx([k - 0.35, k + 0.35], q[0], q[1], color="tab:orange", alpha=0.25)
            jitter = np.random.default_rng(k).uniform(-0.2, 0.2, len(d))
            ax.scatter(d, k + jitter, s=3, color="tab:blue", alpha=0.4)
        ax.set_xlabel(f"{name} hand speed [m/s]")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(1, len(prims) + 1), labels, fontsize=8)
    fig.suptitle(title or f"Phase I primitives, {hand_state} hand: segment speeds "
                 f"(box: distribution, shaded: descriptor Q1-Q3)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def write_phase1_report(primitives: list[Primitive], executions: list[ExecutionSeries],
                        out_dir: str | Path, config: DiscoveryConfig | None = None,
                        header: str = "") -> dict[str, Path]:
    """table_i.md / table_i.csv / figure5_<hand>.png in out_dir; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"table_md": out / "table_i.md", "table_csv": out / "table_i.csv"}
    counts = defaultdict(int)
    for ex in executions:
        counts[ex.hand_state] += 1
    text = [header or "# Phase I: discovered behaviour primitives (Table I)", "",
            "Executions: " + ", ".join(f"{n} {h}" for h, n in sorted(counts.items())), "",
            "Labels are attached for the report only, from the paper's Table I signature; "
            "the algorithm names a primitive by its signature.", "", table_report(primitives)]
    paths["table_md"].write_text("\n".join(text))
    write_table_csv(primitives, paths["table_csv"])
    segs = primitive_segments(executions, primitives, config)
    for hand in ("open", "clenched"):
        p = out / f"figure5_{hand}.png"
        if plot_speed_distributions(primitives, segs, hand, p):
            paths[f"figure5_{hand}"] = p
    return paths
