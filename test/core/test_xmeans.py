"""X-means picks the number of well-separated Gaussian blobs by BIC."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils.estimator_checks import parametrize_with_checks

from affordance_ros.core.phase2.xmeans import XMeans, bic_score


def blobs(k, dim, n_per=150, sep=10.0, seed=0):
    rng = np.random.default_rng(seed)
    centres = np.zeros((k, dim))
    centres[:, 0] = sep * np.arange(k)  # centres 10 sigma apart along axis 0
    if dim > 1:
        centres[:, 1] = rng.uniform(-2, 2, k)
    x = np.concatenate([c + rng.standard_normal((n_per, dim)) for c in centres])
    return x, np.repeat(np.arange(k), n_per)


@pytest.mark.parametrize("k", [1, 2, 3, 4])
@pytest.mark.parametrize("dim", [1, 3, 8])
def test_finds_known_number_of_blobs(k, dim):
    for seed in range(2):
        x, truth = blobs(k, dim, seed=seed)
        model = XMeans(k_max=6, random_state=seed).fit(x)
        assert model.n_clusters_ == k, (k, dim, seed, model.history_)
        # every found cluster is one true blob
        for j in range(k):
            assert len(np.unique(truth[model.labels_ == j])) == 1


def test_single_gaussian_and_uniform_data_give_one_cluster():
    rng = np.random.default_rng(3)
    assert XMeans(k_max=5, random_state=0).fit(rng.standard_normal((2000, 2))).n_clusters_ == 1
    assert XMeans(k_max=5, random_state=0).fit(rng.uniform(size=(1000, 1))).n_clusters_ == 1


def test_k_max_caps_and_discrete_values_are_handled():
    x, _ = blobs(4, 2)
    assert XMeans(k_max=2, random_state=0).fit(x).n_clusters_ == 2
    # exactly repeated values (a visibility effect: 0 or -1) have zero within-cluster variance
    v = np.r_[np.zeros(300), -np.ones(100)][:, None]
    model = XMeans(k_max=5, random_state=0).fit(v)
    assert model.n_clusters_ == 2 and np.isfinite(model.bic_)
    assert XMeans(k_max=5, random_state=0).fit(np.zeros((50, 1))).n_clusters_ == 1


def test_sklearn_estimator_contract_and_seeding():
    x, _ = blobs(3, 2)
    est = XMeans(k_max=4, n_init=2, random_state=7)
    assert est.get_params()["k_max"] == 4
    a = clone(est).fit(x)
    b = clone(est).fit(x)
    assert np.array_equal(a.labels_, b.labels_)
    assert np.array_equal(a.predict(x), a.labels_)
    with pytest.raises(ValueError):
        XMeans(k_min=3, k_max=2).fit(x)


def test_bic_prefers_the_true_partition():
    x, truth = blobs(2, 2)
    centres = np.array([x[truth == j].mean(0) for j in range(2)])
    one = bic_score(x, np.zeros(len(x), int), x.mean(0, keepdims=True), 1e-9)
    two = bic_score(x, truth, centres, 1e-9)
    assert two > one


def test_input_validation_is_sklearns():
    x, _ = blobs(2, 2, n_per=20)
    model = XMeans(k_max=3, n_init=1, random_state=0).fit(x)
    assert model.n_features_in_ == 2 and model.n_iter_ == len(model.history_)
    with pytest.raises(ValueError, match="X has 3 features, but XMeans is expecting 2"):
        model.predict(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="Input X contains NaN"):
        XMeans().fit(np.r_[x, [[np.nan, 0.0]]])
    with pytest.raises(ValueError, match="Expected 2D array, got 1D array"):
        XMeans().fit(x[:, 0])


# Small settings keep the whole list to about a second. No check needs skipping; sklearn itself
# skips check_array_api_input unless SCIPY_ARRAY_API=1 is set.
@parametrize_with_checks([XMeans(k_max=3, n_init=1)])
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)
