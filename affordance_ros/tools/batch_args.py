"""The command-line arguments both batch explorations (phase1_batch, phase2_batch) share:
where the run writes and reads its settings, its seed, and how its trials are spread."""

from __future__ import annotations

import argparse
from pathlib import Path

from affordance_ros.core.common.parallel import BACKENDS

DEFAULT_PARAMS = Path(__file__).resolve().parents[2] / "config" / "explorer.yaml"


def add_batch_arguments(parser: argparse.ArgumentParser, output: str) -> None:
    """--output (default `output`), --params, --seed, --workers, --backend, --address and
    --no-progress; the seed is None unless given (the YAML's then holds)."""
    parser.add_argument("--output", default=output, help="output folder")
    parser.add_argument("--params", default=str(DEFAULT_PARAMS), help="explorer YAML")
    parser.add_argument("--seed", type=int)
    parser.add_argument("--workers", type=int, default=2, help="PyBullet worker processes")
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="local: a process pool; ray: Ray tasks (requirements-cluster.txt, "
                             "docs/cluster.md)")
    parser.add_argument("--address", help="ray: a running cluster's address (auto or "
                                          "HOST:PORT; default: a local Ray with --workers "
                                          "CPUs for the run)")
    parser.add_argument("--no-progress", action="store_true")
