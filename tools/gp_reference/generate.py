#!/usr/bin/env python3
"""Reference suite for cl1's GP hyperparameter fit (issue 15).

Writes, under framework/tests/gp_reference/:

* NAME.inputs.csv / NAME.targets.csv for every data set below (header row, full precision);
* reference.json: per set, scikit-learn's best log marginal likelihood over its own 5 starts
  (the initial kernel plus n_restarts_optimizer = 4 random starts drawn uniformly in the log
  bounds), the hyperparameters it found, and its fit time.

The model is cl1's: a zero-mean GP with the squared-exponential ARD kernel and white noise,
    k(x, x') = sigma_f^2 exp(-1/2 sum_i (x_i - x'_i)^2 / l_i^2),   y = g(x) + N(0, sigma^2),
which in scikit-learn is ConstantKernel * RBF(ARD) + WhiteKernel with every bound at its
default (1e-5, 1e5) and initial value 1, normalize_y=False, and alpha=0 (scikit-learn's
default alpha=1e-10 adds a jitter cl1 does not add; with alpha=0 the two likelihoods are the
same function: -1/2 y^T K^-1 y - 1/2 log det K - N/2 log 2 pi). scikit-learn's theta is
(log sigma_f^2, log l_i, log sigma^2).

Timing: single-threaded BLAS (OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1 are set
before numpy is imported), wall time of GaussianProcessRegressor.fit, best of one run.

Usage: python3 tools/gp_reference/generate.py   (needs numpy and scikit-learn; pip install
scikit-learn). Deterministic: every data set has its own seed.
"""

import os

for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

import json  # noqa: E402
import pathlib  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import sklearn  # noqa: E402
from sklearn.gaussian_process import GaussianProcessRegressor  # noqa: E402
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parents[2] / "framework" / "tests" / "gp_reference"
RESTARTS = 4  # n_restarts_optimizer: 5 starts in all


def sets():
    """(name, description, X (N x d), y) for every data set."""
    out = []

    rng = np.random.default_rng(1)
    x = rng.uniform(0, 10, (30, 1))
    y = np.sin(x[:, 0]) + 0.1 * rng.standard_normal(30)
    out.append(("sine_1d_n30", "sin x + N(0, 0.1^2), x ~ U[0, 10]", x, y))

    rng = np.random.default_rng(2)
    x = rng.uniform(-2, 2, (200, 2))
    f = np.sin(2 * x[:, 0]) * np.cos(x[:, 1])
    y = 1e-2 * (f + 0.05 * rng.standard_normal(200))
    out.append(("tiny_scale_2d_n200", "1e-2 (sin 2x0 cos x1 + N(0, 0.05^2))", x, y))

    rng = np.random.default_rng(3)
    x = rng.uniform(0, 5, (300, 3))
    f = np.sin(x[:, 0]) + 0.3 * x[:, 1] ** 2 - np.cos(2 * x[:, 2])
    y = 1e3 * (f + 0.1 * rng.standard_normal(300))
    out.append(("huge_scale_3d_n300", "1e3 (sin x0 + 0.3 x1^2 - cos 2x2 + N(0, 0.1^2))", x, y))

    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, (500, 4))
    f = np.sin(3 * x[:, 0]) + 0.5 * x[:, 1] ** 2 + 0.1 * x[:, 2]
    y = f + 0.1 * rng.standard_normal(500)
    out.append(("ard_4d_n500", "sin 3x0 + 0.5 x1^2 + 0.1 x2 (x3 irrelevant) + N(0, 0.1^2)", x, y))

    rng = np.random.default_rng(5)
    x = np.sort(rng.uniform(-3, 3, (100, 1)), axis=0)
    y = 10 * np.exp(-x[:, 0] ** 2) * np.cos(3 * x[:, 0]) + 1e-6 * rng.standard_normal(100)
    out.append(("nearly_noiseless_1d_n100", "10 exp(-x^2) cos 3x + N(0, 1e-12)", x, y))

    rng = np.random.default_rng(6)
    x = rng.uniform(0, 1, (150, 2))
    y = 2.0 * rng.standard_normal(150)
    out.append(("pure_noise_2d_n150", "N(0, 2^2), independent of x", x, y))

    rng = np.random.default_rng(7)
    x = np.column_stack([rng.uniform(0, 6, 120), np.full(120, 3.0)])
    y = np.cos(x[:, 0]) + 0.05 * rng.standard_normal(120)
    out.append(("constant_column_2d_n120", "cos x0 + N(0, 0.05^2), x1 = 3 for every row", x, y))

    rng = np.random.default_rng(8)
    x = rng.uniform(0, 20, (2000, 1))
    f = 5 * np.sin(x[:, 0]) + 2 * np.cos(0.3 * x[:, 0])
    y = f + 0.5 * f.std() * rng.standard_normal(2000)
    out.append(("half_noise_1d_n2000", "5 sin x + 2 cos 0.3x + noise of half the signal's std", x, y))

    rng = np.random.default_rng(9)
    x = rng.uniform(-1, 1, (80, 2))
    y = 100 + 20 * np.sin(2 * x[:, 0] + x[:, 1]) + 0.5 * rng.standard_normal(80)
    out.append(("offset_2d_n80", "100 + 20 sin(2x0 + x1) + N(0, 0.5^2): a mean the zero-mean GP must fit", x, y))
    return out


def write_csv(path, header, columns):
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for row in zip(*columns):
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def fit(x, y):
    d = x.shape[1]
    kernel = ConstantKernel() * RBF(length_scale=np.ones(d)) + WhiteKernel()
    gpr = GaussianProcessRegressor(
        kernel=kernel, alpha=0.0, normalize_y=False, n_restarts_optimizer=RESTARTS, random_state=0
    )
    start = time.perf_counter()
    gpr.fit(x, y)
    seconds = time.perf_counter() - start
    k = gpr.kernel_
    return {
        "log_marginal_likelihood": float(gpr.log_marginal_likelihood_value_),
        "signal_std": float(np.sqrt(k.k1.k1.constant_value)),
        "lengthscales": [float(v) for v in np.atleast_1d(k.k1.k2.length_scale)],
        "noise_std": float(np.sqrt(k.k2.noise_level)),
        "fit_seconds": seconds,
    }


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    records = []
    for name, description, x, y in sets():
        d = x.shape[1]
        write_csv(OUT / f"{name}.inputs.csv", [f"x_{i}" for i in range(d)], x.T)
        write_csv(OUT / f"{name}.targets.csv", ["y"], [y])
        ref = fit(x, y)
        print(f"{name}: N = {len(y)}, d = {d}, LML = {ref['log_marginal_likelihood']:.4f}, "
              f"{ref['fit_seconds']:.2f} s")
        records.append({"name": name, "description": description, "points": len(y),
                        "inputs": d, "sklearn": ref})
    doc = {
        "generator": "tools/gp_reference/generate.py",
        "sklearn_version": sklearn.__version__,
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "model": "ConstantKernel() * RBF(length_scale=ones(d)) + WhiteKernel(), default bounds "
                 "(1e-5, 1e5), alpha=0, normalize_y=False",
        "starts": f"initial kernel + n_restarts_optimizer={RESTARTS} (random_state=0)",
        "threads": "OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1",
        "sets": records,
    }
    (OUT / "reference.json").write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
