#!/usr/bin/env python3
"""Write urdf/cell.urdf (bar + 7-DOF arm + 16-DOF hand + TF frames) and urdf/table.urdf.

The files are generated from config/sim_cell.yaml (default) and committed; the output is
deterministic, and test/core/test_urdf.py fails if the committed files are stale.
Usage: scripts/generate_urdf.py [--config config/sim_cell.yaml] [--out urdf] [--check]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from affordance_ros.core.cell.config import SimCellConfig  # noqa: E402
from affordance_ros.core.cell.urdf import cell_urdf, table_urdf  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "config" / "sim_cell.yaml")
    parser.add_argument("--out", type=Path, default=ROOT / "urdf")
    parser.add_argument("--check", action="store_true",
                        help="do not write; exit 1 if the files differ from the generator")
    args = parser.parse_args(argv)
    cfg = SimCellConfig.from_yaml(args.config) if args.config.exists() else SimCellConfig()
    files = {"cell.urdf": cell_urdf(cfg), "table.urdf": table_urdf(cfg)}
    stale = []
    for name, text in files.items():
        path = args.out / name
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(str(path))
            continue
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")
    if stale:
        print("stale (run scripts/generate_urdf.py): " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
