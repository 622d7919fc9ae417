"""Effect predictor: (f0, alpha) -> effect category, a multi-class RBF SVM (paper Sec. III-B).

* Inputs are standardised (StandardScaler); the SVC is sklearn's (libsvm, one-vs-one).
* Hyperparameters: C in 2^-5..2^15, gamma in 2^-15..2^3 (exponent step 2, the paper's grid,
  110 points), chosen by stratified k-fold cross-validated balanced accuracy. `search`:
    - "grid": every point (the reference; ~105 s at 2200 x 34 with n_jobs=2 here);
    - "coarse_to_fine" (default): every other exponent (step 4; 30 points) with 3-fold CV on a
      stratified half of the data, then the full-resolution 3 x 3 neighbourhoods of the best
      `refine_top` coarse points, then a 3 x 3 neighbourhood at half the step (exponent step 1)
      around the best, these with the full data and `cv` folds;
    - "halving": sklearn's HalvingGridSearchCV over the full grid (successive halving on the
      number of samples).
  scripts/benchmark_learning.py compares their accuracy and time.
* Category = argmax of the one-vs-rest decision values (votes + bounded confidences, as
  sklearn's `decision_function_shape="ovr"`), i.e. sklearn's predict with break_ties=True.
* Probabilities (without the deprecated SVC(probability=True)): softmax of those decision values
  divided by a temperature T fitted to minimise the log loss of *out-of-fold* decision values
  (cross_val_predict with the chosen C, gamma). One SVC at run time, so prediction stays cheap;
  argmax of the probabilities is the predicted category.
* The decision function is evaluated from plain arrays (support vectors, dual coefficients,
  intercepts, gamma: RBFDecision), the same code in memory and after loading a model file; a
  test checks it against sklearn's decision_function to 1e-9.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.experimental import enable_halving_search_cv  # noqa: F401  (registers the class)
from sklearn.model_selection import (
    GridSearchCV,
    HalvingGridSearchCV,
    StratifiedKFold,
    cross_val_predict,
)
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils import check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from affordance_ros.core.phase2.dataset import SHAPES

SEARCH_METHODS = ("coarse_to_fine", "grid", "halving")


def perfect_features(shapes, dimensions, alpha, poses=None) -> np.ndarray:
    """"Perfect object information" inputs: shape one-hot (box, cylinder, sphere), canonical
    dimensions [m] (box x, y, z; cylinder d, d, h; sphere d, d, d), then, given the
    ground-truth `poses` ([x, y, z, qx, qy, qz, qw] per object), the object's half extents
    [m] along the approach direction d(alpha), across it and vertically (what the hand meets:
    a box turned 45 degrees is deeper than its sides) and its orientation in that frame
    (approach_moments, 6 values), then alpha."""
    rows = []
    alpha = np.asarray(alpha, float).reshape(len(shapes), -1)
    for i, (shape, dims, a) in enumerate(zip(shapes, dimensions, alpha)):
        if shape not in SHAPES:
            raise ValueError(f"unknown shape {shape!r} (perfect features need ground truth)")
        onehot = [float(shape == s) for s in SHAPES]
        d = list(map(float, dims))
        want = {"box": 3, "cylinder": 2, "sphere": 1}[shape]
        if len(d) != want:
            raise ValueError(f"{shape} needs {want} dimensions, got {len(d)}")
        canon = d if shape == "box" else [d[0], d[0], d[1]] if shape == "cylinder" else d * 3
        extents = []
        if poses is not None:
            pose = np.asarray(poses[i], float)
            if pose.shape != (7,) or not np.all(np.isfinite(pose)):
                raise ValueError(f"object {i}: pose must be 7 finite numbers, got {poses[i]}")
            extents = (approach_extents(shape, d, pose[3:], float(a[0]))
                       + approach_moments(shape, d, pose[3:], float(a[0])))
        rows.append(onehot + canon + list(extents) + list(a))
    return np.asarray(rows, float)


def _approach_frame(quaternion, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """(object rotation matrix, rows d(alpha) = (cos, sin, 0), z x d, world z)."""
    r = Rotation.from_quat(np.asarray(quaternion, float)).as_matrix()  # scalar-last xyzw
    axes = np.array([[math.cos(alpha), math.sin(alpha), 0.0],
                     [-math.sin(alpha), math.cos(alpha), 0.0], [0.0, 0.0, 1.0]])
    return r, axes


def approach_extents(shape: str, dims, quaternion, alpha: float) -> list[float]:
    """Half extents [m] of the object along d(alpha) = (cos, sin, 0), across it (z x d) and
    along world z, from its dimensions and orientation (xyzw)."""
    r, axes = _approach_frame(quaternion, alpha)
    out = []
    for u in axes:
        local = r.T @ u  # u in the object's frame
        if shape == "box":
            out.append(float(np.abs(local) @ (np.asarray(dims) / 2)))
        elif shape == "cylinder":  # axis = body z
            c = min(abs(local[2]), 1.0)
            out.append(dims[0] / 2 * math.sqrt(1 - c * c) + dims[1] / 2 * c)
        else:
            out.append(dims[0] / 2)
    return out


def approach_moments(shape: str, dims, quaternion, alpha: float) -> list[float]:
    """The object's orientation relative to the approach, free of its symmetries: the tensor
    M = sum_i h_i^2 a_i a_i^T over its axes a_i with half sizes h_i (box: 3 axes; cylinder:
    axis h/2, radius in the plane across it; sphere: radius^2 I), expressed in the approach
    frame (d(alpha), z x d, z), as sign(m) sqrt(|m|) [m] of m_dd, m_cc, m_zz, m_dc, m_dz,
    m_cz. A box's half turn or a cylinder flipped end over end gives the same M, but unlike
    the extents it tells a box turned +30 degrees from one turned -30 degrees, and which way
    a lying cylinder points. (Rotation matrices or quaternions would not be unique.)"""
    r, axes = _approach_frame(quaternion, alpha)
    if shape == "box":
        m = r @ np.diag((np.asarray(dims, float) / 2) ** 2) @ r.T
    elif shape == "cylinder":
        a = r[:, 2]
        m = ((dims[0] / 2) ** 2 * (np.eye(3) - np.outer(a, a))
             + (dims[1] / 2) ** 2 * np.outer(a, a))
    else:
        m = (dims[0] / 2) ** 2 * np.eye(3)
    m = axes @ m @ axes.T
    v = np.array([m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]])
    v[np.abs(v) < 1e-15] = 0.0  # rounding residue, which the square root would blow up
    return (np.sign(v) * np.sqrt(np.abs(v))).tolist()


# -- the RBF decision function from arrays --------------------------------------------------
@dataclass
class RBFDecision:
    """libsvm one-vs-one RBF decision values from the fitted arrays (no sklearn at run time).

    For the class pair (i, j), i < j, in sklearn's order (0,1), (0,2), ..., (1,2), ...:
    d_ij(x) = sum_{s in SV_i} dual_coef[j-1, s] K(x, s) + sum_{s in SV_j} dual_coef[i, s] K(x, s)
              + intercept[ij],   K(x, s) = exp(-gamma |x - s|^2);  d_ij > 0 votes for i.
    Two classes: sklearn's sign convention (one value, > 0 = classes[1])."""

    support_vectors: np.ndarray  # (n_sv, d), grouped by class
    dual_coef: np.ndarray  # (n_classes - 1, n_sv)
    intercept: np.ndarray  # (n_pairs,)
    n_support: np.ndarray  # (n_classes,)
    gamma: float
    classes: np.ndarray  # (n_classes,) labels

    @classmethod
    def from_svc(cls, svc: SVC) -> RBFDecision:
        if svc.kernel != "rbf":
            raise ValueError("only RBF SVCs are supported")
        return cls(np.array(svc.support_vectors_, float), np.array(svc.dual_coef_, float),
                   np.array(svc.intercept_, float), np.array(svc.n_support_, np.int64),
                   float(svc._gamma), np.array(svc.classes_))

    def kernel(self, x: np.ndarray) -> np.ndarray:
        sv = self.support_vectors
        d2 = ((x * x).sum(1)[:, None] + (sv * sv).sum(1)[None] - 2.0 * x @ sv.T)
        return np.exp(-self.gamma * np.maximum(d2, 0.0))

    def ovo(self, x: np.ndarray) -> np.ndarray:
        """(n, n_pairs) pairwise decision values (sklearn's decision_function_shape='ovo')."""
        k = self.kernel(np.asarray(x, float))
        m = len(self.classes)
        if m == 2:
            return (k @ self.dual_coef[0] + self.intercept[0])[:, None]
        start = np.concatenate([[0], np.cumsum(self.n_support)])
        out = np.empty((k.shape[0], m * (m - 1) // 2))
        p = 0
        for i in range(m):
            si = slice(start[i], start[i + 1])
            for j in range(i + 1, m):
                sj = slice(start[j], start[j + 1])
                out[:, p] = (k[:, si] @ self.dual_coef[j - 1, si]
                             + k[:, sj] @ self.dual_coef[i, sj] + self.intercept[p])
                p += 1
        return out

    def ovr(self, x: np.ndarray) -> np.ndarray:
        """(n, n_classes) one-vs-rest scores, see ovr_scores."""
        return ovr_scores(self.ovo(x), len(self.classes))


def ovr_scores(dec: np.ndarray, m: int) -> np.ndarray:
    """One-vs-rest scores from (n, n_pairs) pairwise decision values: votes of the pairwise
    machines plus their summed confidences squashed into (-1/3, 1/3) (sklearn's 'ovr' shape,
    so ties break by confidence). Two classes: (-d/2, d/2)."""
    dec = np.asarray(dec, float).reshape(len(dec), -1)
    if m == 2:
        return np.hstack([-dec / 2.0, dec / 2.0])
    votes = np.zeros((dec.shape[0], m))
    conf = np.zeros((dec.shape[0], m))
    p = 0
    for i in range(m):
        for j in range(i + 1, m):
            d = dec[:, p]
            votes[:, i] += d > 0
            votes[:, j] += d <= 0
            conf[:, i] += d
            conf[:, j] -= d
            p += 1
    return votes + conf / (3.0 * (np.abs(conf) + 1.0))


def softmax(z: np.ndarray) -> np.ndarray:
    e = np.exp(z - z.max(1, keepdims=True))
    return e / e.sum(1, keepdims=True)


def fit_temperature(scores: np.ndarray, y_index: np.ndarray) -> float:
    """T > 0 minimising the log loss of softmax(scores / T) for the true class indices."""
    def loss(log_t):
        p = softmax(scores / np.exp(log_t))
        return -np.mean(np.log(np.clip(p[np.arange(len(y_index)), y_index], 1e-12, None)))
    res = minimize_scalar(loss, bounds=(np.log(1e-3), np.log(1e3)), method="bounded")
    return float(np.exp(res.x))


# -- hyperparameter search -----------------------------------------------------------------
def _exponents(lo: int, hi: int, step: int) -> list[int]:
    return list(range(lo, hi + 1, step))


@dataclass
class SearchResult:
    method: str
    C: float
    gamma: float
    score: float  # cross-validated balanced accuracy of the chosen point
    evaluated: int  # (C, gamma) points scored
    seconds: float
    table: list[tuple[float, float, float]]  # (log2 C, log2 gamma, score) of every point


def search_hyperparameters(x, y, method="coarse_to_fine", c_exponents=(-5, 15),
                           gamma_exponents=(-15, 3), step=2, cv=5, refine_top=2,
                           class_weight=None, n_jobs=None, random_state=None) -> SearchResult:
    """Choose (C, gamma) for an RBF SVC on standardised x (see the module doc)."""
    if method not in SEARCH_METHODS:
        raise ValueError(f"unknown search {method!r}; one of {SEARCH_METHODS}")
    rng = check_random_state(random_state)
    t0 = time.perf_counter()
    svc = SVC(kernel="rbf", class_weight=class_weight, cache_size=500)
    c_grid = _exponents(*c_exponents, step)
    g_grid = _exponents(*gamma_exponents, step)

    def folds(k):
        return StratifiedKFold(k, shuffle=True, random_state=rng.randint(2**31 - 1))

    def grid(points, xs, ys, k):
        gs = GridSearchCV(svc, [{"C": [2.0 ** c], "gamma": [2.0 ** g]} for c, g in points],
                          scoring="balanced_accuracy", cv=folds(k), n_jobs=n_jobs, refit=False)
        gs.fit(xs, ys)
        return [(c, g, float(s)) for (c, g), s in zip(points, gs.cv_results_["mean_test_score"])]

    if method == "grid":
        table = grid([(c, g) for c in c_grid for g in g_grid], x, y, cv)
    elif method == "halving":
        hs = HalvingGridSearchCV(svc, {"C": [2.0 ** c for c in c_grid],
                                       "gamma": [2.0 ** g for g in g_grid]},
                                 scoring="balanced_accuracy", cv=folds(cv), factor=3,
                                 n_jobs=n_jobs, random_state=rng.randint(2**31 - 1), refit=False)
        with warnings.catch_warnings():  # early rounds' small subsets may miss a class
            warnings.simplefilter("ignore", UserWarning)
            hs.fit(x, y)
        last = hs.cv_results_["iter"] == hs.n_iterations_ - 1
        table = [(float(np.log2(p["C"])), float(np.log2(p["gamma"])), float(s))
                 for p, s, keep in zip(hs.cv_results_["params"],
                                       hs.cv_results_["mean_test_score"], last) if keep]
        best = max(table, key=lambda t: t[2])
        return SearchResult(method, 2.0 ** best[0], 2.0 ** best[1], best[2],
                            len(hs.cv_results_["params"]), time.perf_counter() - t0, table)
    else:
        # 1) coarse: every other exponent, stratified half of the data, 3 folds
        half = _half(y, rng)
        coarse = grid([(c, g) for c in c_grid[::2] for g in g_grid[::2]], x[half], y[half],
                      min(3, cv))
        coarse.sort(key=lambda t: -t[2])
        # 2) full-resolution neighbourhoods of the best coarse points, full data
        lo_c, hi_c = c_exponents
        lo_g, hi_g = gamma_exponents
        todo = []
        for c, g, _ in coarse[:refine_top]:
            todo += [(c + dc, g + dg) for dc in (-step, 0, step) for dg in (-step, 0, step)]
        todo = sorted({p for p in todo if lo_c <= p[0] <= hi_c and lo_g <= p[1] <= hi_g})
        table = grid(todo, x, y, cv)
        # 3) half-step neighbourhood of the best so far
        c, g, _ = max(table, key=lambda t: t[2])
        h = step / 2
        fine = sorted({(c + dc, g + dg) for dc in (-h, 0, h) for dg in (-h, 0, h)
                       if (dc, dg) != (0, 0)
                       and lo_c <= c + dc <= hi_c and lo_g <= g + dg <= hi_g} - set(todo))
        table += grid(fine, x, y, cv)
        n_eval = len(coarse) + len(table)
        best = max(table, key=lambda t: t[2])
        return SearchResult(method, 2.0 ** best[0], 2.0 ** best[1], best[2], n_eval,
                            time.perf_counter() - t0, coarse + table)
    best = max(table, key=lambda t: t[2])
    return SearchResult(method, 2.0 ** best[0], 2.0 ** best[1], best[2], len(table),
                        time.perf_counter() - t0, table)


def _half(y, rng) -> np.ndarray:
    idx = []
    for c in np.unique(y):
        members = np.flatnonzero(y == c)
        idx.append(rng.choice(members, max(len(members) // 2, min(len(members), 3)),
                              replace=False))
    return np.sort(np.concatenate(idx))


# -- the estimator -------------------------------------------------------------------------
class EffectPredictor(ClassifierMixin, BaseEstimator):
    """Standardise -> RBF SVC with searched (C, gamma) -> categories and probabilities.

    Given C and gamma, no search is run. Learned: scaler_ (StandardScaler), svc_ (SVC),
    rbf_ (RBFDecision), classes_, search_ (SearchResult or None), C_, gamma_, temperature_,
    n_features_in_.
    """

    def __init__(self, search="coarse_to_fine", C=None, gamma=None, c_exponents=(-5, 15),
                 gamma_exponents=(-15, 3), step=2, cv=5, refine_top=2, class_weight=None,
                 calibrate=True, n_jobs=None, random_state=None):
        self.search = search
        self.C = C
        self.gamma = gamma
        self.c_exponents = c_exponents
        self.gamma_exponents = gamma_exponents
        self.step = step
        self.cv = cv
        self.refine_top = refine_top
        self.class_weight = class_weight
        self.calibrate = calibrate
        self.n_jobs = n_jobs
        self.random_state = random_state

    def fit(self, X, y):
        x, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        n_classes = len(np.unique(y))
        if n_classes < 2:
            raise ValueError(f"the effect predictor needs at least 2 categories, got "
                             f"{n_classes} class")
        rng = check_random_state(self.random_state)
        self.scaler_ = StandardScaler().fit(x)
        xs = self.scaler_.transform(x)
        if self.C is not None and self.gamma is not None:
            self.search_ = None
            self.C_, self.gamma_ = float(self.C), float(self.gamma)
        else:
            self.search_ = search_hyperparameters(
                xs, y, self.search, self.c_exponents, self.gamma_exponents, self.step, self.cv,
                self.refine_top, self.class_weight, self.n_jobs, rng.randint(2**31 - 1))
            self.C_, self.gamma_ = self.search_.C, self.search_.gamma
        self.svc_ = SVC(kernel="rbf", C=self.C_, gamma=self.gamma_, cache_size=500,
                        class_weight=self.class_weight).fit(xs, y)
        self.rbf_ = RBFDecision.from_svc(self.svc_)
        self.classes_ = self.svc_.classes_
        self.temperature_ = 1.0
        if self.calibrate:
            counts = np.unique(y, return_counts=True)[1]
            k = int(min(self.cv, counts.min()))
            if k >= 2:
                oof = cross_val_predict(
                    SVC(kernel="rbf", C=self.C_, gamma=self.gamma_, cache_size=500,
                        class_weight=self.class_weight, decision_function_shape="ovo"),
                    xs, y, cv=StratifiedKFold(k, shuffle=True,
                                              random_state=rng.randint(2**31 - 1)),
                    method="decision_function", n_jobs=self.n_jobs)
                scores = ovr_scores(oof, len(self.classes_))
                self.temperature_ = fit_temperature(scores, np.searchsorted(self.classes_, y))
        return self

    def _ovr(self, X) -> np.ndarray:
        """(n, n_classes) one-vs-rest scores, the basis of predict and predict_proba."""
        check_is_fitted(self, "rbf_")
        x = validate_data(self, X, dtype=np.float64, reset=False)
        return self.rbf_.ovr(self.scaler_.transform(x))

    def decision_function(self, X) -> np.ndarray:
        """One-vs-rest scores (n, n_classes); with two classes sklearn's (n,) shape, > 0
        for classes_[1]."""
        scores = self._ovr(X)
        return scores[:, 1] - scores[:, 0] if len(self.classes_) == 2 else scores

    def predict_proba(self, X) -> np.ndarray:
        return softmax(self._ovr(X) / self.temperature_)

    def predict(self, X) -> np.ndarray:
        scores = self._ovr(X)  # first: it raises NotFittedError before classes_ is read
        return self.classes_[scores.argmax(1)]
