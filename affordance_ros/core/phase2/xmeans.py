"""X-means (Pelleg & Moore 2000): k-means that chooses k in [k_min, k_max] by the Bayesian
information criterion, on scikit-learn's KMeans.

Model: a mixture of spherical Gaussians with one shared variance and hard assignments. For n
points in R dimensions split into K clusters of sizes n_k with squared-error sum SSE,

    sigma^2 = SSE / (R (n - K))                                  (unbiased ML estimate)
    log L   = sum_k n_k log(n_k / n) - n R / 2 log(2 pi sigma^2) - R (n - K) / 2
    p       = (K - 1) + K R + 1                                  (weights, centres, variance)
    BIC     = log L - p / 2 log n                                (larger is better)

Improve-Params runs KMeans from the current centres; Improve-Structure tries to split every
cluster in two (2-means on its own points) and keeps a split when the children's BIC on those
points beats the parent's. Splits are taken best-first while k <= k_max. The loop stops when
no split is accepted; the model with the best global BIC seen is kept.

The variance has a floor (`variance_floor` x the data's mean per-dimension variance) so that
clusters of identical points (e.g. a visibility effect of exactly 0) give a finite BIC.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.cluster import KMeans
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits


def bic_score(x: np.ndarray, labels: np.ndarray, centers: np.ndarray,
              min_variance: float) -> float:
    """BIC of a hard-assignment spherical Gaussian mixture (formula in the module doc)."""
    n, r = x.shape
    k = centers.shape[0]
    if n <= k:
        return -np.inf
    sse = float(((x - centers[labels]) ** 2).sum())
    variance = max(sse / (r * (n - k)), min_variance)
    counts = np.bincount(labels, minlength=k).astype(float)
    counts = counts[counts > 0]
    log_l = (float((counts * np.log(counts / n)).sum())
             - n * r / 2.0 * np.log(2.0 * np.pi * variance)
             - sse / (2.0 * variance))
    params = (k - 1) + k * r + 1
    return log_l - params / 2.0 * np.log(n)


class XMeans(ClusterMixin, BaseEstimator):
    """k-means with k chosen by BIC in [k_min, k_max].

    Learned attributes: cluster_centers_ (k, R), labels_ (n,), n_clusters_, bic_ (global BIC of
    the kept model), history_ (list of (k, bic) per Improve-Params step), n_iter_ (number of
    those steps; max_iter bounds the Lloyd iterations of each KMeans run within them),
    inertia_, n_features_in_.
    """

    def __init__(self, k_min: int = 1, k_max: int = 5, n_init: int = 3, max_iter: int = 300,
                 variance_floor: float = 1e-6, random_state=None):
        self.k_min = k_min
        self.k_max = k_max
        self.n_init = n_init
        self.max_iter = max_iter
        self.variance_floor = variance_floor
        self.random_state = random_state

    def _kmeans(self, x, k, init, rng) -> KMeans:
        n_init = 1 if not isinstance(init, str) else self.n_init
        km = KMeans(n_clusters=k, init=init, n_init=n_init, max_iter=self.max_iter,
                    random_state=rng.randint(np.iinfo(np.int32).max))
        return km.fit(x)

    def fit(self, X, y=None):
        # KMeans' OpenMP threads on a loaded 2-core machine: one Lloyd run took ~40-600 ms
        # instead of ~3-8 ms single-threaded (measured); the data here are small.
        with threadpool_limits(limits=1, user_api="openmp"):
            return self._fit(X)

    def _fit(self, X):
        x = validate_data(self, X, dtype=np.float64)
        if not 1 <= self.k_min <= self.k_max:
            raise ValueError(f"need 1 <= k_min <= k_max, got {self.k_min}, {self.k_max}")
        rng = check_random_state(self.random_state)
        n_distinct = len(np.unique(x, axis=0))
        k_max = min(self.k_max, n_distinct)
        k_min = min(self.k_min, k_max)
        scale = float(x.var(axis=0).mean())
        min_var = self.variance_floor * scale if scale > 0 else 1e-300

        km = self._kmeans(x, k_min, "k-means++", rng)
        centers, labels = km.cluster_centers_, km.labels_
        best = (bic_score(x, labels, centers, min_var), centers, labels)
        self.history_ = [(k_min, best[0])]
        while centers.shape[0] < k_max:
            proposals = []  # (BIC gain, cluster index, child centres)
            for j in range(centers.shape[0]):
                pts = x[labels == j]
                if len(pts) < 4 or len(np.unique(pts, axis=0)) < 2:
                    continue
                child = self._kmeans(pts, 2, "k-means++", rng)
                parent_bic = bic_score(pts, np.zeros(len(pts), int), pts.mean(0, keepdims=True),
                                       min_var)
                child_bic = bic_score(pts, child.labels_, child.cluster_centers_, min_var)
                if child_bic > parent_bic:
                    proposals.append((child_bic - parent_bic, j, child.cluster_centers_))
            if not proposals:
                break
            proposals.sort(key=lambda p: -p[0])
            room = k_max - centers.shape[0]
            split = {j: c for _, j, c in proposals[:room]}
            new_centers = []
            for j in range(centers.shape[0]):
                new_centers.extend(split[j] if j in split else [centers[j]])
            km = self._kmeans(x, len(new_centers), np.asarray(new_centers), rng)
            centers, labels = km.cluster_centers_, km.labels_
            # KMeans can leave a cluster empty when points coincide; drop empty centres.
            used = np.unique(labels)
            if len(used) < centers.shape[0]:
                centers = centers[used]
                labels = np.searchsorted(used, labels)
            score = bic_score(x, labels, centers, min_var)
            self.history_.append((centers.shape[0], score))
            if score > best[0]:
                best = (score, centers, labels)
            if len(used) < len(new_centers):
                break  # no distinct structure left to split
        self.bic_, self.cluster_centers_, self.labels_ = best
        self.n_clusters_ = self.cluster_centers_.shape[0]
        self.n_iter_ = len(self.history_)
        self.inertia_ = float(((x - self.cluster_centers_[self.labels_]) ** 2).sum())
        return self

    def predict(self, X) -> np.ndarray:
        check_is_fitted(self, "cluster_centers_")
        x = validate_data(self, X, dtype=np.float64, reset=False)
        d = ((x[:, None, :] - self.cluster_centers_[None]) ** 2).sum(-1)
        return d.argmin(1)
