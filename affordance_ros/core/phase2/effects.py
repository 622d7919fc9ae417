"""Effect categories by 2-level channel-based clustering (paper Algorithm 2).

Lower level, per channel c of the effect vector (visibility, tactile, position, shape; slices
in core.phase2.features.CHANNELS):

    k_max <- K_MAX
    loop:
        n_opt times: X-means(k_max) on the channel's effects (standardised per dimension)
        keep the clustering whose predictor (f0, alpha) -> cluster is most accurate
            (cross-validated; a clustering with k = 1 is kept only when every run gave k = 1)
        if k = 1: the channel carries no categories; stop
        check every cluster one-vs-rest with an SVM: accuracy >= threshold?
        all pass: accept the channel's k categories; stop
        else: k_max <- k - 1 and repeat (X-means would find the same k again at any k_max >= k,
              so this is "decrease k_max by one" without the repeats that cannot change k)

With `ignore_vanished` (default), the position and shape channels are clustered only on the
instances whose object is seen before and after: once the object is out of sight its "change"
is just -f0, which would split the vanished instances again by their initial size and place
(the visibility channel already tells that they vanished); those instances form one extra
"absent" group of the channel. Position (metres) is clustered in its own units, shape
(pixel counts, metres, normals) standardised per dimension (`standardize_channels`).

Upper level: every instance gets the tuple of its accepted channels' clusters (Cartesian
product); combinations with fewer than `min_category_size` members are discarded, the others
are checked one-vs-rest; unpredictable ones are discarded with their instances, and the check is
repeated on what is left until every remaining combination passes. With `discard` "worst"
(default) each round discards only the least predictable combination: an unpredictable one
drags down the one-vs-rest accuracy of the combinations it resembles, so discarding every
failing one at once ("all") can take a predictable category with it (measured: grasped 0.78
beside an unpredictable palm-only touch 0.71 in one round, 0.96 once that one is gone).

Accuracy measure: **balanced accuracy** (mean per-class recall). A category of 5 % of the data
would reach 95 % plain accuracy by never being predicted; balanced accuracy gives that 50 %.
The SVMs of the checks use class_weight='balanced', RBF, gamma='scale', C = `check_C`, on
standardised (f0, alpha), `check_folds`-fold stratified cross-validation on at most
`check_max_samples` instances (a stratified subsample, for speed).

Suggested category names come from the prototypes (mean effect of the members) and the
thresholds in LabelRules, never from category ids.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.model_selection import StratifiedKFold, cross_val_score
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from affordance_ros.core.phase2.features import (
    CHANNEL_ORDER,
    CHANNELS,
    ENTITY_LENGTH,
    TACTILE_INDEX,
    VISIBILITY_INDEX,
)
from affordance_ros.core.phase2.xmeans import XMeans

# Channels that describe the object itself: undefined once it is out of sight.
MEASURED_ON_OBJECT = ("position", "shape")
# The upper level's rounds discard the least predictable failing combination, or all of them.
DISCARD_RULES = ("worst", "all")


@dataclass(frozen=True)
class LabelRules:
    """Thresholds that turn a prototype effect into words (suggested category names)."""

    visibility_drop: float = -0.5  # visibility change below this: "disappeared"
    visibility_rise: float = 0.5  # above this: "appeared"
    tactile_rise: float = 0.05  # convolved-touch change above this: "grasped"
    tactile_drop: float = -0.05  # below this: "released"
    position_change: float = 0.03  # [m] |position change| above this: "pushed" / "moved"


def describe_effect(prototype, rules: LabelRules | None = None,
                    channels=CHANNEL_ORDER) -> str:
    """Suggested name of an effect prototype (a category's mean effect over all channels, also
    those that carried no categories of their own), e.g. "grasped and disappeared"."""
    r = rules or LabelRules()
    p = np.asarray(prototype, float).reshape(ENTITY_LENGTH)
    words = []
    if "tactile" in channels:
        if p[TACTILE_INDEX] > r.tactile_rise:
            words.append("grasped")
        elif p[TACTILE_INDEX] < r.tactile_drop:
            words.append("released")
    vanished = "visibility" in channels and p[VISIBILITY_INDEX] < r.visibility_drop
    if vanished:
        words.append("disappeared")
    elif "visibility" in channels and p[VISIBILITY_INDEX] > r.visibility_rise:
        words.append("appeared")
    elif "position" in channels and np.linalg.norm(p[CHANNELS["position"]]) > r.position_change:
        words.append("moved" if "grasped" in words else "pushed")
    return " and ".join(words) if words else "no change"


def describe_channel_cluster(channel: str, prototype, rules: LabelRules | None = None) -> str:
    """A short word for one channel cluster's prototype (Table II)."""
    r = rules or LabelRules()
    p = np.asarray(prototype, float).reshape(-1)
    if channel == "visibility":
        return ("disappeared" if p[0] < r.visibility_drop else
                "appeared" if p[0] > r.visibility_rise else "unchanged")
    if channel == "tactile":
        return ("touch rises" if p[0] > r.tactile_rise else
                "touch falls" if p[0] < r.tactile_drop else "unchanged")
    if channel == "position":
        n = float(np.linalg.norm(p))
        return f"moved {n:.2f} m" if n > r.position_change else "unchanged"
    return f"|change| {float(np.linalg.norm(p)):.3g}"


@dataclass
class ChannelAttempt:
    """One pass of the lower level for one channel at one k_max (a Table II row)."""

    k_max: int
    k: int
    predictor_accuracy: float  # best of the n_opt clusterings (nan when k = 1)
    run_ks: list[int]  # k of each of the n_opt X-means runs
    prototypes: np.ndarray  # (k, channel dim) mean raw effect per cluster
    member_counts: list[int]
    ovr_accuracies: list[float]  # one-vs-rest balanced accuracy per cluster
    accepted: bool


@dataclass
class ChannelResult:
    name: str
    k: int  # categories carried (1 = none)
    accepted: bool
    centers: np.ndarray  # (k, dim) cluster centres in the standardised channel space
    prototypes: np.ndarray  # (k, dim) mean raw effect of the members
    effect_mean: np.ndarray  # (dim,) standardisation of the channel's effects
    effect_scale: np.ndarray
    labels: np.ndarray  # (n,) cluster per training instance (absent rows: absent_cluster)
    attempts: list[ChannelAttempt] = field(default_factory=list)
    absent_cluster: int | None = None  # index of the "object not seen" group, if any
    absent_count: int = 0


@dataclass
class EffectCategory:
    id: int
    label: str
    prototype: np.ndarray  # (ENTITY_LENGTH,) mean effect of the members
    member_count: int
    channel_clusters: dict[str, int]  # accepted channel -> its cluster index
    accuracy: float  # one-vs-rest balanced accuracy at the upper level

    def to_json(self) -> dict:
        d = asdict(self)
        d["prototype"] = [float(v) for v in self.prototype]
        return d

    @classmethod
    def from_json(cls, d: dict) -> EffectCategory:
        return cls(int(d["id"]), str(d["label"]), np.asarray(d["prototype"], float),
                   int(d["member_count"]), {k: int(v) for k, v in d["channel_clusters"].items()},
                   float(d["accuracy"]))


@dataclass
class Combination:
    """An upper-level combination (Table III candidate) and what happened to it."""

    clusters: dict[str, int]
    member_count: int
    accuracy: float  # nan when too small to check
    kept: bool
    # Suggested name of its members' mean effect: also for a discarded combination, so a
    # report can say that e.g. "grasped and disappeared" was found but failed the check.
    label: str = ""


def _balanced_cv(x, y, folds, C, seed, n_jobs) -> float:
    classes, counts = np.unique(y, return_counts=True)
    if len(classes) < 2:
        return float("nan")
    folds = int(min(folds, counts.min()))
    if folds < 2:
        return 0.0
    svc = SVC(C=C, gamma="scale", class_weight="balanced")
    cv = StratifiedKFold(folds, shuffle=True, random_state=seed)
    return float(np.mean(cross_val_score(svc, x, y, cv=cv, scoring="balanced_accuracy",
                                         n_jobs=n_jobs)))


def _stratified_subset(y, max_n, rng) -> np.ndarray:
    n = len(y)
    if n <= max_n:
        return np.arange(n)
    keep = []
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        take = max(int(round(len(idx) * max_n / n)), min(len(idx), 3))
        keep.append(rng.choice(idx, take, replace=False))
    return np.sort(np.concatenate(keep))


class ChannelEffectClustering(BaseEstimator):
    """Paper Algorithm 2. fit(X, effects): X = (n, d) predictor inputs (f0, alpha); effects =
    (n, ENTITY_LENGTH) f_after - f_before.

    Learned: channels_ (ChannelResult per channel, in `channels` order), categories_
    (EffectCategory list, ids 0..m-1), combinations_ (every upper-level candidate),
    labels_ ((n,) category id, -1 = discarded instance), accepted_channels_.
    """

    def __init__(self, channels=CHANNEL_ORDER, k_max: int = 5, n_opt: int = 5,
                 accuracy_threshold: float = 0.75, check_folds: int = 3,
                 check_max_samples: int = 1000, check_C: float = 10.0,
                 min_category_size: int = 10, discard: str = "worst",
                 ignore_vanished: bool = True, standardize_channels=("shape",),
                 label_rules: LabelRules | None = None, n_jobs=None, random_state=None):
        self.channels = channels
        self.k_max = k_max
        self.n_opt = n_opt
        self.accuracy_threshold = accuracy_threshold
        self.check_folds = check_folds
        self.check_max_samples = check_max_samples
        self.check_C = check_C
        self.min_category_size = min_category_size
        self.discard = discard
        self.ignore_vanished = ignore_vanished
        self.standardize_channels = standardize_channels
        self.label_rules = label_rules
        self.n_jobs = n_jobs
        self.random_state = random_state

    # -- checks ---------------------------------------------------------------------------
    def _accuracy(self, xs, y, rng) -> float:
        """Cross-validated balanced accuracy of (f0, alpha) -> y on a stratified subset."""
        idx = _stratified_subset(y, self.check_max_samples, rng)
        return _balanced_cv(xs[idx], y[idx], self.check_folds, self.check_C,
                            int(rng.randint(2**31 - 1)), self.n_jobs)

    def _one_vs_rest(self, xs, y, rng) -> list[float]:
        out = []
        for c in np.unique(y):
            if np.sum(y == c) < self.min_category_size:
                out.append(0.0)  # too few members to be a category
                continue
            out.append(self._accuracy(xs, (y == c).astype(int), rng))
        return out

    # -- lower level ----------------------------------------------------------------------
    def _fit_channel(self, name, xs, effects, present, rng) -> ChannelResult:
        """Lower level for one channel on the rows where its effect is measured (`present`);
        the other rows (object vanished) form one extra 'absent' cluster, index k."""
        e_all = effects[:, CHANNELS[name]]
        e, xp = e_all[present], xs[present]
        mean = e.mean(0)
        scale = e.std(0) if name in self.standardize_channels else np.ones(e.shape[1])
        scale[scale < 1e-12] = 1.0
        z = (e - mean) / scale
        attempts = []
        k_max = self.k_max
        best = None
        while k_max >= 2:
            runs, seen = [], {}
            for _ in range(self.n_opt):
                xm = XMeans(k_max=k_max, random_state=rng.randint(2**31 - 1)).fit(z)
                # identical partitions (common in 1-d channels) are scored once
                key = _partition_key(xm.labels_)
                if key not in seen:
                    seen[key] = (self._accuracy(xp, xm.labels_, rng) if xm.n_clusters_ > 1
                                 else np.nan)
                runs.append((xm, seen[key]))
            multi = [r for r in runs if r[0].n_clusters_ > 1]
            best, acc = max(multi, key=lambda r: r[1]) if multi else runs[0]
            labels, k = best.labels_, best.n_clusters_
            protos = np.array([e[labels == j].mean(0) for j in range(k)])
            counts = [int(np.sum(labels == j)) for j in range(k)]
            ovr = self._one_vs_rest(xp, labels, rng) if k > 1 else []
            ok = k > 1 and all(a >= self.accuracy_threshold for a in ovr)
            attempts.append(ChannelAttempt(k_max, k, float(acc), [r[0].n_clusters_ for r in runs],
                                           protos, counts, ovr, ok))
            if k == 1 or ok:
                break
            k_max = k - 1
        if not attempts or not attempts[-1].accepted:
            labels, k, best = np.zeros(len(e), int), 1, None
            if not attempts or attempts[-1].k > 1:  # k_max ran down to 1
                attempts.append(ChannelAttempt(1, 1, float("nan"), [], e.mean(0, keepdims=True),
                                               [len(e)], [], False))
        ok = best is not None
        full = np.full(len(e_all), k, int)  # absent rows -> cluster k
        full[present] = labels
        absent = None if present.all() else k
        centers = best.cluster_centers_ if ok else np.zeros((1, e.shape[1]))
        protos = (np.array([e[labels == j].mean(0) for j in range(k)]) if ok
                  else e.mean(0, keepdims=True))
        return ChannelResult(name, k if ok else 1, ok, centers, protos, mean, scale, full,
                             attempts, absent, int((~present).sum()))

    # -- upper level ----------------------------------------------------------------------
    def fit(self, X, effects):
        x = np.asarray(X, dtype=np.float64)
        eff = np.asarray(effects, dtype=np.float64)
        if x.ndim != 2 or eff.shape != (x.shape[0], ENTITY_LENGTH):
            raise ValueError(f"need X (n, d) and effects (n, {ENTITY_LENGTH}), got {x.shape} and "
                             f"{eff.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(eff))):
            raise ValueError("X and effects must be finite")
        if self.discard not in DISCARD_RULES:
            raise ValueError(f"discard must be one of {DISCARD_RULES}, not {self.discard!r}")
        unknown = [c for c in self.channels if c not in CHANNELS]
        if unknown:
            raise ValueError(f"unknown channels {unknown}; known: {list(CHANNELS)}")
        rng = check_random_state(self.random_state)
        xs = StandardScaler().fit_transform(x)
        seen_before = x[:, VISIBILITY_INDEX] > 0.5
        seen_after = (x[:, VISIBILITY_INDEX] + eff[:, VISIBILITY_INDEX]) > 0.5
        everywhere = np.ones(len(x), bool)
        self.channels_ = []
        for c in self.channels:
            present = (seen_before & seen_after if self.ignore_vanished and c in MEASURED_ON_OBJECT
                       else everywhere)
            if present.sum() < 2:
                present = everywhere
            self.channels_.append(self._fit_channel(c, xs, eff, present, rng))
        accepted = [ch for ch in self.channels_ if ch.accepted]
        self.accepted_channels_ = [ch.name for ch in accepted]
        n = len(x)
        if accepted:
            codes = np.stack([ch.labels for ch in accepted], 1)
        else:
            codes = np.zeros((n, 0), int)
        self.combinations_ = []
        status = self._combine(codes, xs, rng)
        names = [ch.name for ch in accepted]
        rules = self.label_rules or LabelRules()
        self.labels_ = np.full(n, -1, int)
        self.categories_ = []
        for combo in sorted(status):
            count, acc, kept = status[combo]
            # A combination is kept or discarded whole: every instance with its code is a member.
            members = np.all(codes == combo, 1)
            proto = eff[members].mean(0)
            label = describe_effect(proto, rules)
            self.combinations_.append(Combination(dict(zip(names, map(int, combo))), count, acc,
                                                  kept, label))
            if not kept:
                continue
            cid = len(self.categories_)
            self.labels_[members] = cid
            self.categories_.append(EffectCategory(
                cid, label, proto, int(members.sum()),
                dict(zip(names, map(int, combo))), float(acc)))
        _unique_labels(self.categories_)
        return self

    def _combine(self, codes, xs, rng) -> dict:
        """The upper level's rounds on the instances' channel-cluster codes ((n, channels)):
        combination tuple -> (member count, one-vs-rest accuracy, kept)."""
        alive = np.ones(len(codes), bool)
        status = {}
        while True:
            combos = sorted({tuple(c) for c in codes[alive]})
            changed = False
            for combo in combos:
                members = alive & np.all(codes == combo, 1)
                if members.sum() < self.min_category_size:
                    status[combo] = (int(members.sum()), float("nan"), False)
                    alive &= ~members
                    changed = True
            combos = sorted({tuple(c) for c in codes[alive]})
            if len(combos) > 1:
                y = np.array([combos.index(tuple(c)) for c in codes[alive]])
                xa = xs[alive]
                ovr = self._one_vs_rest(xa, y, rng)
                for combo, acc in zip(combos, ovr):
                    kept = acc >= self.accuracy_threshold
                    status[combo] = (int(np.sum(y == combos.index(combo))), acc, kept)
                failed = [combo for combo, acc in zip(combos, ovr)
                          if acc < self.accuracy_threshold]
                if self.discard == "worst" and failed:
                    failed = [min(failed, key=lambda c: ovr[combos.index(c)])]
                for combo in failed:
                    alive &= ~np.all(codes == combo, 1)
                changed |= bool(failed)
            elif combos:
                status[combos[0]] = (int(alive.sum()), float("nan"), True)
            if not changed:
                break
        return status

    def assign(self, effects) -> np.ndarray:
        """Category id of new effect vectors (nearest cluster per accepted channel), -1 for a
        discarded combination."""
        check_is_fitted(self, "categories_")
        eff = np.asarray(effects, dtype=np.float64).reshape(-1, ENTITY_LENGTH)
        accepted = [ch for ch in self.channels_ if ch.accepted]
        lookup = {tuple(c.channel_clusters[ch.name] for ch in accepted): c.id
                  for c in self.categories_}
        codes = []
        vanished = eff[:, VISIBILITY_INDEX] < -0.5  # assumes the object was seen before
        for ch in accepted:
            z = (eff[:, CHANNELS[ch.name]] - ch.effect_mean) / ch.effect_scale
            code = ((z[:, None, :] - ch.centers[None]) ** 2).sum(-1).argmin(1)
            if ch.absent_cluster is not None:
                code[vanished] = ch.absent_cluster
            codes.append(code)
        codes = np.stack(codes, 1) if codes else np.zeros((len(eff), 0), int)
        return np.array([lookup.get(tuple(c), -1) for c in codes], int)


def _partition_key(labels) -> bytes:
    """Labels renumbered by first appearance: equal keys = the same partition."""
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    return order[inverse].astype(np.int32).tobytes()


def _unique_labels(categories: list[EffectCategory]) -> None:
    seen: dict[str, int] = {}
    for cat in categories:
        base = cat.label
        seen[base] = seen.get(base, 0) + 1
        if seen[base] > 1:
            cat.label = f"{base} ({seen[base]})"


def channel_table_rows(clustering: ChannelEffectClustering, rules: LabelRules | None = None):
    """Table II rows: one per channel attempt (channel, k_max, k, cluster prototypes, member
    counts, one-vs-rest accuracies, accepted)."""
    rows = []
    for ch in clustering.channels_:
        for at in ch.attempts:
            rows.append({
                "channel": ch.name, "k_max": at.k_max, "k": at.k,
                "runs_k": " ".join(map(str, at.run_ks)),
                "predictor_accuracy": at.predictor_accuracy,
                "prototypes": [[float(v) for v in p] for p in at.prototypes],
                "prototype_names": [describe_channel_cluster(ch.name, p, rules)
                                    for p in at.prototypes],
                "member_counts": at.member_counts,
                "ovr_accuracies": [float(a) for a in at.ovr_accuracies],
                "accepted": at.accepted})
    return rows


def combination_names(combo: dict[str, int]) -> str:
    return ", ".join(f"{k}:{v}" for k, v in combo.items()) or "(none)"


__all__ = ["ChannelEffectClustering", "ChannelResult", "EffectCategory", "LabelRules",
           "channel_table_rows", "combination_names", "describe_channel_cluster",
           "describe_effect"]
