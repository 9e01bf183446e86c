"""`cl1.GaussianProcess` against independent computations: scikit-learn's
GaussianProcessRegressor with the same fixed kernel, finite differences of the mean, and
`cl1 learn`'s bound on the same data."""

import json

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern

import cl1

SIGNAL, LENGTHSCALES, NOISE = 1.3, [0.7, 1.9], 0.05


def data(seed=0, n=25, outputs=1):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2.0, 2.0, size=(n, 2))
    y = np.column_stack([np.sin(x[:, 0] + k) * np.cos(0.5 * x[:, 1]) for k in range(outputs)])
    y += 0.01 * rng.standard_normal(y.shape)
    return x, y


def sklearn_gp(x, y, kernel):
    return GaussianProcessRegressor(kernel=kernel, alpha=NOISE**2, optimizer=None, normalize_y=False).fit(x, y)


def rbf():
    return ConstantKernel(SIGNAL**2, "fixed") * RBF(LENGTHSCALES, "fixed")


def test_mean_and_std_agree_with_scikit_learn():
    x, y = data()
    xs = np.random.default_rng(1).uniform(-2.5, 2.5, size=(40, 2))
    gp = cl1.GaussianProcess(signal_std=SIGNAL, lengthscales=LENGTHSCALES, noise_std=NOISE)
    assert gp.fit(x, y[:, 0], optimize=False) is gp
    mean, std = gp.predict(xs, return_std=True)
    ref = sklearn_gp(x, y[:, 0], rbf())
    ref_mean, ref_std = ref.predict(xs, return_std=True)
    assert mean.shape == std.shape == (40,)
    np.testing.assert_allclose(mean, ref_mean, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(std, ref_std, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(gp.predict(xs), ref_mean, rtol=1e-8, atol=1e-12)
    assert gp.log_marginal_likelihood_ == pytest.approx(ref.log_marginal_likelihood_value_, rel=1e-9)


def test_two_outputs_are_two_independent_gps():
    x, y = data(outputs=2)
    xs = np.random.default_rng(2).uniform(-2.0, 2.0, size=(15, 2))
    gp = cl1.GaussianProcess(signal_std=SIGNAL, lengthscales=LENGTHSCALES, noise_std=NOISE).fit(x, y, optimize=False)
    mean, std, grad = gp.predict(xs, return_std=True, return_grad=True)
    assert mean.shape == std.shape == (15, 2) and grad.shape == (15, 2, 2)
    for k in range(2):
        ref_mean, ref_std = sklearn_gp(x, y[:, k], rbf()).predict(xs, return_std=True)
        np.testing.assert_allclose(mean[:, k], ref_mean, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(std[:, k], ref_std, rtol=1e-8, atol=1e-12)


def test_gradients_agree_with_finite_differences():
    x, y = data()
    gp = cl1.GaussianProcess(signal_std=SIGNAL, lengthscales=LENGTHSCALES, noise_std=NOISE).fit(x, y[:, 0], optimize=False)
    xs = np.random.default_rng(3).uniform(-2.0, 2.0, size=(10, 2))
    _, _, grad = gp.predict(xs, return_grad=True)
    assert grad.shape == (10, 2)
    h = 1e-5
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (gp.predict(xs + e) - gp.predict(xs - e)) / (2 * h)
        np.testing.assert_allclose(grad[:, j], fd, rtol=1e-6, atol=1e-8)


def test_the_fit_is_determined_by_its_seed_and_does_not_lower_the_likelihood():
    x, y = data(n=30)
    start = cl1.GaussianProcess(signal_std=1.0, lengthscales=[1.0], noise_std=0.1).fit(x, y[:, 0], optimize=False)
    fits = [cl1.GaussianProcess(noise_std=0.1).fit(x, y[:, 0], restarts=3, seed=s) for s in (4, 4)]
    assert fits[0].hyperparameters_ == fits[1].hyperparameters_
    assert fits[0].log_marginal_likelihood_ >= start.log_marginal_likelihood_
    # The fitted model is the exact GP of its fitted hyperparameters (scikit-learn's, refit).
    h = fits[0].hyperparameters_[0]
    kernel = ConstantKernel(h["signal_std"] ** 2, "fixed") * RBF(h["lengthscales"], "fixed")
    ref = GaussianProcessRegressor(kernel=kernel, alpha=h["noise_std"] ** 2, optimizer=None).fit(x, y[:, 0])
    np.testing.assert_allclose(fits[0].predict(x[:5]), ref.predict(x[:5]), rtol=1e-7, atol=1e-10)


def test_uniform_bound_is_what_cl1_learn_computes(cli, tmp_path):
    x, y = data(n=20)
    np.savetxt(tmp_path / "X.csv", x, delimiter=",", header="a,b", comments="", fmt="%.17g")
    np.savetxt(tmp_path / "Y.csv", y, delimiter=",", header="y", comments="", fmt="%.17g")
    cli(
        "learn", "--inputs", tmp_path / "X.csv", "--targets", tmp_path / "Y.csv",
        "--signal-std", SIGNAL, "--lengthscales", ",".join(map(str, LENGTHSCALES)),
        "--noise-std", NOISE, "--bound", "--box=-2:2,-2:2", "--delta", 0.01,
        "--points", 30, "--bound-out", tmp_path / "B.json",
    )
    expected = json.loads((tmp_path / "B.json").read_text())
    x2, y2 = np.loadtxt(tmp_path / "X.csv", delimiter=",", skiprows=1), np.loadtxt(tmp_path / "Y.csv", delimiter=",", skiprows=1)
    gp = cl1.GaussianProcess(signal_std=SIGNAL, lengthscales=LENGTHSCALES, noise_std=NOISE).fit(x2, y2, optimize=False)
    bound = gp.uniform_bound([[-2, 2], [-2, 2]], delta=0.01, points=30)
    assert bound == expected
    assert bound["value"] > 0 and bound["rigorous"]
    # Given hyperparameters: Theorem 3's setting (under the GP model, Assumption 4).
    assert bound["hyperparameters_from_same_data"] is False
    assert "Assumption 4" in bound["probability"]


def test_a_bound_after_fitting_on_the_same_data_says_so(cli, tmp_path):
    # Issue 29: fitted hyperparameters depend on the data the bound is conditioned on, which
    # Theorem 3 does not cover; the dict says so, as `cl1 learn --fit --bound` does.
    x, y = data(n=20)
    gp = cl1.GaussianProcess(signal_std=SIGNAL, lengthscales=LENGTHSCALES, noise_std=NOISE).fit(x, y[:, 0])
    bound = gp.uniform_bound([[-2, 2], [-2, 2]], delta=0.01, points=30)
    assert bound["rigorous"] and bound["hyperparameters_from_same_data"] is True
    np.savetxt(tmp_path / "X.csv", x, delimiter=",", header="a,b", comments="", fmt="%.17g")
    np.savetxt(tmp_path / "Y.csv", y, delimiter=",", header="y", comments="", fmt="%.17g")
    cli(
        "learn", "--inputs", tmp_path / "X.csv", "--targets", tmp_path / "Y.csv", "--fit",
        "--bound", "--box=-2:2,-2:2", "--delta", 0.01, "--points", 30, "--bound-out", tmp_path / "B.json",
    )
    assert json.loads((tmp_path / "B.json").read_text())["hyperparameters_from_same_data"] is True


def test_bad_arguments_are_bad_input():
    x, y = data()
    with pytest.raises(cl1.BadInput, match="noise_std"):
        cl1.GaussianProcess(noise_std=0.0)
    with pytest.raises(cl1.BadInput, match="dimension mismatch"):
        cl1.GaussianProcess().fit(x, y[:-1, 0])
    gp = cl1.GaussianProcess().fit(x, y[:, 0], optimize=False)
    with pytest.raises(cl1.BadInput, match="dimension mismatch"):
        gp.predict(np.zeros((3, 5)))
    with pytest.raises(cl1.BadInput, match="`box`"):
        gp.uniform_bound([[1, 0], [0, 1]])
    with pytest.raises(cl1.BadInput, match="kernel|unknown"):
        cl1.GaussianProcess(kernel="no_such_kernel").fit(x, y[:, 0], optimize=False)
    with pytest.raises(cl1.Cl1Error, match="not fitted"):
        cl1.GaussianProcess().predict(x)


def test_a_plugin_kernel_agrees_with_scikit_learns_matern(plugin_library):
    cl1.plugins.load(plugin_library("cl1_matern"))
    x, y = data()
    xs = np.random.default_rng(5).uniform(-2.0, 2.0, size=(20, 2))
    gp = cl1.GaussianProcess(kernel="matern52", signal_std=SIGNAL, lengthscales=LENGTHSCALES, noise_std=NOISE)
    mean, std = gp.fit(x, y[:, 0], optimize=False).predict(xs, return_std=True)
    kernel = ConstantKernel(SIGNAL**2, "fixed") * Matern(LENGTHSCALES, "fixed", nu=2.5)
    ref_mean, ref_std = sklearn_gp(x, y[:, 0], kernel).predict(xs, return_std=True)
    np.testing.assert_allclose(mean, ref_mean, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(std, ref_std, rtol=1e-8, atol=1e-12)
