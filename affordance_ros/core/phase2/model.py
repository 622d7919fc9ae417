"""A trained affordance model (effect categories + effect predictor) and its file format.

File: one NumPy .npz archive (read with allow_pickle=False, so loading never runs code):

    metadata          uint8 array, UTF-8 JSON: format, format_version, behavior, alpha_dim,
                      feature_names (entity layout), categories (id, label, prototype,
                      member_count, channel_clusters, accuracy), channels (Algorithm 2 structure),
                      gamma, temperature, training metadata, sha256 of every array below
    scaler_mean, scaler_scale          (d,)  standardisation of (f0, alpha), d = 32 + alpha_dim
    support_vectors                    (n_sv, d)
    dual_coef                          (n_categories - 1, n_sv)
    intercept                          (n_pairs,)
    n_support, classes                 (n_categories,) int64

Anything that does not fit (unreadable archive, missing array, wrong format or version,
another feature layout, inconsistent shapes, checksum mismatch) raises ModelFormatError with
the reason.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from affordance_ros.core.phase2.effects import EffectCategory
from affordance_ros.core.phase2.features import (
    CHANNELS,
    ENTITY_LENGTH,
    VISIBILITY_INDEX,
    entity_feature_names,
)
from affordance_ros.core.phase2.predictor import RBFDecision, softmax

MODEL_FORMAT = "affordance_ros/effect_model"
MODEL_VERSION = 1
_ARRAYS = ("scaler_mean", "scaler_scale", "support_vectors", "dual_coef", "intercept",
           "n_support", "classes")


class ModelFormatError(ValueError):
    """A model file that cannot be used (the message says why)."""


class ModelInputError(ValueError):
    """A prediction request that does not fit the model (the message says why)."""


@dataclass
class Prediction:
    category_id: int
    label: str
    prototype: np.ndarray  # (ENTITY_LENGTH,) prototype effect of the category
    probabilities: np.ndarray  # (n_categories,) indexed by category id
    labels: list[str]  # category labels, same order


@dataclass
class EffectModel:
    behavior: str
    alpha_dim: int
    categories: list[EffectCategory]
    channels: list[dict]
    scaler_mean: np.ndarray
    scaler_scale: np.ndarray
    decision: RBFDecision  # classes = category ids
    temperature: float = 1.0
    training: dict = field(default_factory=dict)

    @property
    def input_length(self) -> int:
        return ENTITY_LENGTH + self.alpha_dim

    @property
    def labels(self) -> list[str]:
        return [c.label for c in self.categories]

    @classmethod
    def from_fitted(cls, clustering, predictor, behavior: str, alpha_dim: int,
                    training: dict | None = None) -> EffectModel:
        """From a fitted ChannelEffectClustering and an EffectPredictor trained on its ids."""
        ids = [c.id for c in clustering.categories_]
        if sorted(int(c) for c in predictor.classes_) != ids:
            raise ValueError("the predictor was not trained on the clustering's category ids")
        # The file keeps the input width only as the scaler's length, which load() requires
        # to be ENTITY_LENGTH + alpha_dim; a mismatch here would write an unloadable model.
        if predictor.n_features_in_ != ENTITY_LENGTH + alpha_dim:
            raise ValueError(f"the predictor takes {predictor.n_features_in_} inputs, a model "
                             f"with alpha_dim {alpha_dim} takes {ENTITY_LENGTH + alpha_dim}")
        return cls(behavior, int(alpha_dim), list(clustering.categories_),
                   channel_structure(clustering), predictor.scaler_.mean_.copy(),
                   predictor.scaler_.scale_.copy(), predictor.rbf_, predictor.temperature_,
                   dict(training or {}))

    # -- prediction ----------------------------------------------------------------------
    def check_input(self, features, alpha) -> np.ndarray:
        f = np.asarray(features, dtype=np.float64).reshape(-1)
        a = np.asarray(alpha, dtype=np.float64).reshape(-1)
        if f.shape[0] != ENTITY_LENGTH:
            raise ModelInputError(
                f"features have {f.shape[0]} entries, the model expects {ENTITY_LENGTH} "
                f"(convolved touch C, visibility, position x y z, 3 surfaces x 9)")
        if a.shape[0] != self.alpha_dim:
            raise ModelInputError(f"parameters have {a.shape[0]} entries, behaviour "
                                  f"{self.behavior!r} takes {self.alpha_dim} (alpha)")
        x = np.concatenate([f, a])
        if not np.all(np.isfinite(x)):
            raise ModelInputError("features or parameters contain NaN or inf")
        return x

    def predict_inputs(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Category ids and probabilities for (n, input_length) rows (f0, alpha)."""
        xs = (np.atleast_2d(np.asarray(x, float)) - self.scaler_mean) / self.scaler_scale
        scores = self.decision.ovr(xs)
        probs = softmax(scores / self.temperature)
        return self.decision.classes[scores.argmax(1)].astype(int), probs

    def predict(self, features, alpha) -> Prediction:
        ids, probs = self.predict_inputs(self.check_input(features, alpha)[None])
        cat = self.categories[int(ids[0])]
        p = np.zeros(len(self.categories))
        p[self.decision.classes.astype(int)] = probs[0]
        return Prediction(cat.id, cat.label, cat.prototype.copy(), p, self.labels)

    def assign_effects(self, effects) -> np.ndarray:
        """Category id of observed effect vectors (n, ENTITY_LENGTH): per accepted channel the
        nearest cluster centre (in the channel's standardised units, an object that vanished
        in its `absent` cluster), then the category of that combination; -1 where the
        combination was discarded as unpredictable. Same rule as
        ChannelEffectClustering.assign, from the saved channel structure."""
        eff = np.atleast_2d(np.asarray(effects, dtype=np.float64))
        if eff.shape[1] != ENTITY_LENGTH or not np.all(np.isfinite(eff)):
            raise ModelInputError(f"effects must be finite (n, {ENTITY_LENGTH}), got "
                                  f"{eff.shape}")
        accepted = [ch for ch in self.channels if ch["accepted"]]
        lookup = {tuple(c.channel_clusters[ch["name"]] for ch in accepted): c.id
                  for c in self.categories}
        vanished = eff[:, VISIBILITY_INDEX] < -0.5
        codes = []
        for ch in accepted:
            lo, hi = ch["slice"]
            z = (eff[:, lo:hi] - np.asarray(ch["effect_mean"])) / np.asarray(ch["effect_scale"])
            centers = np.asarray(ch["centers"], float)
            code = ((z[:, None, :] - centers[None]) ** 2).sum(-1).argmin(1)
            if ch.get("absent_cluster") is not None:
                code[vanished] = int(ch["absent_cluster"])
            codes.append(code)
        codes = np.stack(codes, 1) if codes else np.zeros((len(eff), 0), int)
        return np.array([lookup.get(tuple(int(v) for v in c), -1) for c in codes], int)

    # -- files -----------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        d = self.decision
        return {"scaler_mean": np.asarray(self.scaler_mean, float),
                "scaler_scale": np.asarray(self.scaler_scale, float),
                "support_vectors": d.support_vectors, "dual_coef": d.dual_coef,
                "intercept": d.intercept, "n_support": np.asarray(d.n_support, np.int64),
                "classes": np.asarray(d.classes, np.int64)}

    def save(self, path: str | Path) -> Path:
        """Write atomically (temporary file + rename): a reader never sees half a model."""
        path = Path(path)
        arrays = self.arrays()
        meta = {"format": MODEL_FORMAT, "format_version": MODEL_VERSION,
                "behavior": self.behavior, "alpha_dim": self.alpha_dim,
                "feature_names": entity_feature_names(),
                "categories": [c.to_json() for c in self.categories],
                "channels": self.channels, "gamma": self.decision.gamma,
                "temperature": self.temperature, "training": self.training,
                "sha256": {k: _digest(v) for k, v in arrays.items()}}
        blob = np.frombuffer(json.dumps(meta, allow_nan=True).encode(), dtype=np.uint8)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, metadata=blob, **arrays)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | Path) -> EffectModel:
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise ModelFormatError(f"model file {path} does not exist") from None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
            raise ModelFormatError(f"{path} is not a readable .npz model file: {exc}") from None
        missing = [k for k in ("metadata", *_ARRAYS) if k not in data]
        if missing:
            raise ModelFormatError(f"{path} lacks array(s) {', '.join(missing)}")
        try:
            meta = json.loads(bytes(data["metadata"].astype(np.uint8)).decode())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ModelFormatError(f"{path}: metadata is not JSON: {exc}") from None
        if not isinstance(meta, dict) or meta.get("format") != MODEL_FORMAT:
            raise ModelFormatError(f"{path} is not an {MODEL_FORMAT} file")
        if meta.get("format_version") != MODEL_VERSION:
            raise ModelFormatError(f"{path}: model format version {meta.get('format_version')!r}"
                                   f", this code reads version {MODEL_VERSION}")
        if meta.get("feature_names") != entity_feature_names():
            raise ModelFormatError(f"{path}: the model's feature layout differs from "
                                   f"core.phase2.features ({len(meta.get('feature_names', []))} "
                                   f"features, expected {ENTITY_LENGTH})")
        for k in _ARRAYS:
            if meta.get("sha256", {}).get(k) != _digest(data[k]):
                raise ModelFormatError(f"{path}: checksum of array {k!r} does not match")
        try:
            model = cls._from_parts(meta, data)
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFormatError(f"{path}: inconsistent model: {exc}") from None
        return model

    @classmethod
    def _from_parts(cls, meta, data) -> EffectModel:
        alpha_dim = int(meta["alpha_dim"])
        d = ENTITY_LENGTH + alpha_dim
        cats = [EffectCategory.from_json(c) for c in meta["categories"]]
        m = len(cats)
        sv, dual, icpt = data["support_vectors"], data["dual_coef"], data["intercept"]
        nsup, classes = data["n_support"], data["classes"]
        problems = []
        if m < 2:
            problems.append(f"{m} categories (need >= 2)")
        if [c.id for c in cats] != list(range(m)):
            problems.append("category ids are not 0..n-1")
        if any(np.asarray(c.prototype).shape != (ENTITY_LENGTH,) for c in cats):
            problems.append(f"a prototype is not {ENTITY_LENGTH} long")
        if data["scaler_mean"].shape != (d,) or data["scaler_scale"].shape != (d,):
            problems.append(f"scaler is not ({d},)")
        elif not np.all(data["scaler_scale"] > 0):
            problems.append("scaler scale has non-positive entries")
        if sv.ndim != 2 or sv.shape[1] != d:
            problems.append(f"support vectors {sv.shape} are not (n, {d})")
        if nsup.shape != (m,) or classes.shape != (m,) or int(nsup.sum()) != sv.shape[0]:
            problems.append("n_support / classes do not match the categories and vectors")
        if dual.shape != (max(m - 1, 1), sv.shape[0]) or icpt.shape != (max(m * (m - 1) // 2,
                                                                            1),):
            problems.append("dual coefficients / intercepts have the wrong shape")
        if sorted(classes.tolist()) != list(range(m)):
            problems.append("classes are not the category ids")
        gamma = float(meta["gamma"])
        if not gamma > 0:
            problems.append("gamma must be > 0")
        if problems:
            raise ValueError("; ".join(problems))
        decision = RBFDecision(sv.astype(float), dual.astype(float), icpt.astype(float),
                               nsup.astype(np.int64), gamma, classes.astype(np.int64))
        return cls(str(meta["behavior"]), alpha_dim, cats, list(meta["channels"]),
                   data["scaler_mean"].astype(float), data["scaler_scale"].astype(float),
                   decision, float(meta["temperature"]), dict(meta.get("training", {})))


def channel_structure(clustering) -> list[dict]:
    """JSON-able Algorithm 2 channel structure of a fitted ChannelEffectClustering."""
    out = []
    for ch in clustering.channels_:
        s = CHANNELS[ch.name]
        out.append({
            "name": ch.name, "slice": [s.start, s.stop], "k": int(ch.k),
            "accepted": bool(ch.accepted), "prototypes": np.asarray(ch.prototypes).tolist(),
            "centers": np.asarray(ch.centers).tolist(),
            "effect_mean": np.asarray(ch.effect_mean).tolist(),
            "effect_scale": np.asarray(ch.effect_scale).tolist(),
            "absent_cluster": ch.absent_cluster,
            "attempts": [{"k_max": a.k_max, "k": a.k,
                          "predictor_accuracy": _num(a.predictor_accuracy),
                          "ovr_accuracies": [_num(v) for v in a.ovr_accuracies],
                          "accepted": a.accepted} for a in ch.attempts]})
    return out


def _num(v):
    v = float(v)
    return v if np.isfinite(v) else None


def _digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()
