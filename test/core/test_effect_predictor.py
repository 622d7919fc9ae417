"""Effect predictor: arrays-only RBF decision function, probabilities, hyperparameter search."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.datasets import make_classification
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils.estimator_checks import parametrize_with_checks

from affordance_ros.core.phase2.predictor import (
    EffectPredictor,
    RBFDecision,
    perfect_features,
    search_hyperparameters,
)


def data(n_classes, n=240, seed=0):
    return make_classification(n_samples=n, n_features=8, n_informative=5,
                               n_classes=n_classes, n_clusters_per_class=1, random_state=seed)


@pytest.mark.parametrize("n_classes", [2, 3, 5])
def test_decision_function_from_arrays_matches_sklearn(n_classes):
    x, y = data(n_classes)
    for C, gamma in ((1.0, 0.1), (100.0, 0.01)):
        ovr = SVC(C=C, gamma=gamma).fit(x, y)
        ovo = SVC(C=C, gamma=gamma, decision_function_shape="ovo").fit(x, y)
        rbf = RBFDecision.from_svc(ovr)
        xt = x + 0.3
        ref_ovo = ovo.decision_function(xt).reshape(len(xt), -1)
        np.testing.assert_allclose(rbf.ovo(xt), ref_ovo, rtol=0, atol=1e-9)
        if n_classes > 2:
            np.testing.assert_allclose(rbf.ovr(xt), ovr.decision_function(xt), rtol=0, atol=1e-9)
        pred = rbf.classes[rbf.ovr(xt).argmax(1)]
        assert np.mean(pred == ovr.predict(xt)) > 0.97  # differs only on vote ties


def test_probabilities_without_probability_true():
    x, y = data(3, n=300)
    p = EffectPredictor(C=4.0, gamma=0.1, random_state=0).fit(x[:200], y[:200])
    proba = p.predict_proba(x[200:])
    np.testing.assert_allclose(proba.sum(1), 1.0)
    assert np.array_equal(p.classes_[proba.argmax(1)], p.predict(x[200:]))
    assert p.temperature_ > 0 and p.temperature_ != 1.0
    assert p.svc_.probability in (False, "deprecated")  # sklearn 1.9 default
    # calibrated: confident predictions are mostly right
    conf = proba.max(1) > 0.8
    assert conf.sum() > 20 and np.mean(p.predict(x[200:])[conf] == y[200:][conf]) > 0.8


def test_estimator_contract():
    x, y = data(3)
    est = EffectPredictor(C=2.0, gamma=0.05, random_state=1)
    a, b = clone(est).fit(x, y), clone(est).fit(x, y)
    np.testing.assert_array_equal(a.decision_function(x), b.decision_function(x))
    assert a.search_ is None and a.C_ == 2.0
    assert a.score(x, y) > 0.8
    with pytest.raises(ValueError, match="at least 2 categories"):
        clone(est).fit(x, np.zeros(len(x)))


def test_coarse_to_fine_is_cheaper_than_the_grid_and_as_good():
    x, y = data(3, n=200, seed=4)
    xs = StandardScaler().fit_transform(x)
    kw = dict(c_exponents=(-5, 15), gamma_exponents=(-15, 3), cv=3, random_state=0)
    grid = search_hyperparameters(xs, y, "grid", **kw)
    smart = search_hyperparameters(xs, y, "coarse_to_fine", **kw)
    assert grid.evaluated == 110 and smart.evaluated < 60
    assert smart.score >= grid.score - 0.03
    with pytest.raises(ValueError, match="unknown search"):
        search_hyperparameters(xs, y, "random", **kw)


def test_perfect_features_layout():
    f = perfect_features(["box", "cylinder", "sphere"], [[0.1, 0.2, 0.3], [0.1, 0.4], [0.2]],
                         [[0.5], [0.0], [-0.5]])
    np.testing.assert_allclose(f, [[1, 0, 0, 0.1, 0.2, 0.3, 0.5],
                                   [0, 1, 0, 0.1, 0.1, 0.4, 0.0],
                                   [0, 0, 1, 0.2, 0.2, 0.2, -0.5]])
    with pytest.raises(ValueError, match="unknown shape"):
        perfect_features([""], [[]], [[0.0]])


def test_perfect_features_with_poses_give_the_extents_the_hand_meets():
    s = np.sqrt(0.5)
    poses = [[0.65, 0, 0.9, 0, 0, 0, 1],  # box upright, axis-aligned
             [0.65, 0, 0.9, 0, 0, np.sin(np.pi / 8), np.cos(np.pi / 8)],  # box turned 45 deg
             [0.65, 0, 0.8, s, 0, 0, s],  # cylinder lying, axis along world y
             [0.65, 0, 0.8, 0, 0, 0, 1]]  # sphere
    f = perfect_features(["box", "box", "cylinder", "sphere"],
                         [[0.1, 0.2, 0.3], [0.1, 0.1, 0.3], [0.1, 0.4], [0.2]],
                         [[0.0], [0.0], [0.0], [0.3]], poses)
    assert f.shape == (4, 16)
    np.testing.assert_allclose(f[0, 6:9], [0.05, 0.1, 0.15])
    np.testing.assert_allclose(f[1, 6:9], [0.1 * s, 0.1 * s, 0.15])  # the diagonal faces d
    np.testing.assert_allclose(f[2, 6:9], [0.05, 0.2, 0.05], atol=1e-12)
    np.testing.assert_allclose(f[3, 6:9], [0.1, 0.1, 0.1])
    # orientation moments: axis-aligned box = its half sizes, no cross terms
    np.testing.assert_allclose(f[0, 9:15], [0.05, 0.1, 0.15, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(f[2, 9:15], [0.05, 0.2, 0.05, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(f[3, 9:16], [0.1, 0.1, 0.1, 0, 0, 0, 0.3], atol=1e-12)


def test_orientation_moments_tell_mirror_turns_apart_but_not_symmetric_ones():
    def yaw(deg):
        h = np.radians(deg) / 2
        return [0.65, 0, 0.9, 0, 0, np.sin(h), np.cos(h)]

    dims = [[0.1, 0.3, 0.2]] * 4
    f = perfect_features(["box"] * 4, dims, [[0.0]] * 4,
                         [yaw(30), yaw(-30), yaw(210), yaw(30)])
    np.testing.assert_allclose(f[0, 6:9], f[1, 6:9])  # the extents cannot tell +-30 deg
    assert f[0, 12] * f[1, 12] < 0 and abs(f[0, 12]) > 0.05  # the d-across moment can
    np.testing.assert_allclose(f[0], f[2], atol=1e-12)  # a half turn is the same box
    # turning the object by +30 deg = approaching it from -30 deg
    g = perfect_features(["box"], dims[:1], [[np.radians(-30)]], [yaw(0)])
    np.testing.assert_allclose(f[3, 6:15], g[0, 6:15], atol=1e-12)
    with pytest.raises(ValueError, match="pose must be 7 finite numbers"):
        perfect_features(["sphere"], [[0.2]], [[0.0]], [[0, 0, 0]])


def test_input_validation_is_sklearns_and_binary_decision_is_svcs():
    x, y = data(2, n=120)
    p = EffectPredictor(C=2.0, gamma=0.05, random_state=0).fit(x, y)
    assert p.n_features_in_ == 8
    for method in (p.predict, p.predict_proba, p.decision_function):
        with pytest.raises(ValueError, match="X has 3 features, but EffectPredictor is "
                                             "expecting 8"):
            method(x[:, :3])
    with pytest.raises(ValueError, match="Input X contains NaN"):
        clone(p).fit(np.where(np.eye(len(x), 8, dtype=bool), np.nan, x), y)
    with pytest.raises(ValueError, match="Unknown label type"):
        clone(p).fit(x, y + 0.5)
    # two classes: sklearn's (n,) decision values, > 0 for classes_[1], the SVC's own
    xs = StandardScaler().fit_transform(x)
    ref = SVC(C=2.0, gamma=0.05).fit(xs, y).decision_function(p.scaler_.transform(x))
    np.testing.assert_allclose(p.decision_function(x), ref, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(p.predict(x), p.classes_[(ref > 0).astype(int)])


# Both paths of fit: given (C, gamma), and a search over a 2 x 2 exponent grid with 2 folds,
# which keeps the list to a few seconds. No check needs skipping; sklearn itself skips
# check_array_api_input unless SCIPY_ARRAY_API=1 is set, and the pandas check without pandas.
@parametrize_with_checks([
    EffectPredictor(C=1.0, gamma=0.1, n_jobs=1),
    EffectPredictor(c_exponents=(0, 2), gamma_exponents=(-2, 0), cv=2, n_jobs=1),
])
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)
