"""The paper's reference figures (paper.yaml beside this module), as the report and the
benchmarks show them beside ours."""

from __future__ import annotations

from importlib import resources

import yaml


def _tuples(value):
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def paper_reference() -> dict:
    """citation, table_i [(label, hand, touch, note)], grasp_speed_threshold,
    table_ii {channel: (k per attempt, accepted)}, table_iii [names], objects, n_train,
    n_test, prediction_accuracy, perfect_information_gain."""
    text = resources.files(__package__).joinpath("paper.yaml").read_text(encoding="utf-8")
    doc = _tuples(yaml.safe_load(text))
    doc["table_i"] = list(doc["table_i"])
    doc["table_iii"] = list(doc["table_iii"])
    return doc
