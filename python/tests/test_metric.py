"""`cl1.Metric` against independent computations: `∂W/∂x` against finite differences of
`W`, `W` against `cl1 metric eval`, `verify` against `cl1 metric verify`."""

import csv

import numpy as np
import pytest

import cl1

METRIC = "worlds/metrics/dubins_car.json"


@pytest.fixture(scope="module")
def metric(repo):
    return cl1.Metric.load(repo / METRIC)


def states(metric, count, seed=0):
    rng = np.random.default_rng(seed)
    n = metric.state_dim
    # Inside the synthesis box where it is finite; positions anywhere (W does not depend on them).
    lo = np.array([-3.0, -3.0, -np.pi, 0.5])[:n]
    hi = np.array([3.0, 3.0, np.pi, 2.0])[:n]
    return rng.uniform(lo, hi, size=(count, n))


def test_dw_agrees_with_finite_differences_of_w(metric):
    xs = states(metric, 8)
    w, dw = metric.eval(xs)
    n = metric.state_dim
    assert w.shape == (8, n, n) and dw.shape == (8, n, n, n)
    np.testing.assert_allclose(w, np.swapaxes(w, 1, 2), rtol=0, atol=1e-12)
    h = 1e-6
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        fd = (metric.eval(xs + e)[0] - metric.eval(xs - e)[0]) / (2 * h)
        np.testing.assert_allclose(dw[:, k], fd, rtol=1e-5, atol=1e-7)
    w0, dw0 = metric.eval(xs[0])
    np.testing.assert_array_equal(w0, w[0])
    np.testing.assert_array_equal(dw0, dw[0])


def test_eval_is_what_cl1_metric_eval_writes(cli, metric, tmp_path):
    xs = states(metric, 5, seed=1)
    n = metric.state_dim
    np.savetxt(tmp_path / "x.csv", xs, delimiter=",", header=",".join(f"x{i}" for i in range(n)), comments="", fmt="%.17g")
    cli("metric", "eval", "--metric", METRIC, "--states", tmp_path / "x.csv", "--out", tmp_path / "w.csv")
    with open(tmp_path / "w.csv") as f:
        rows = list(csv.reader(f))
    values = np.array([[float(v) for v in r] for r in rows[1:]])
    w, dw = metric.eval(np.loadtxt(tmp_path / "x.csv", delimiter=",", skiprows=1))
    # The CSV's W_r_c columns, then dW_r_c_dx_k by k, r, c (written with `{:e}`: shortest round trip).
    np.testing.assert_array_equal(values[:, : n * n], w.reshape(5, -1))
    np.testing.assert_array_equal(values[:, n * n :], dw.reshape(5, -1))


def test_verify_agrees_with_cl1_metric_verify(cli, metric):
    report = metric.verify(samples=5, random=50, time_budget=120)
    done = cli("metric", "verify", "--metric", METRIC, "--samples", 5, "--random", 50, "--time-budget", 120, check_status=(0, 1))
    assert report["passed"] == (done.returncode == 0)
    assert done.stdout.strip().splitlines()[-1] == ("pass" if report["passed"] else "fail")
    assert f"verification on {report['states']} states" in done.stdout
    assert report["failures"] == [l.strip()[len("FAIL: "):] for l in done.stdout.splitlines() if l.strip().startswith("FAIL: ")]


def test_properties_and_errors(metric, tmp_path):
    assert metric.system_name == "dubins_car"
    lo, hi = metric.w_bounds
    assert 0 < lo <= hi
    w, _ = metric.eval(states(metric, 20, seed=2))
    eig = np.linalg.eigvalsh(w)
    assert eig.min() >= lo * (1 - 1e-9) and eig.max() <= hi * (1 + 1e-9)
    metric.save(tmp_path / "m.json")
    again = cl1.Metric.load(tmp_path / "m.json")
    xs = states(metric, 3, seed=3)
    np.testing.assert_array_equal(again.eval(xs)[0], metric.eval(xs)[0])
    with pytest.raises(cl1.BadInput, match="states"):
        metric.eval(np.zeros((2, metric.state_dim + 1)))
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(cl1.BadInput, match="bad.json"):
        cl1.Metric.load(tmp_path / "bad.json")


def test_synthesize_is_what_cl1_metric_synth_writes(cli, tmp_path):
    cli("metric", "synth", "--system", "dubins_car", "--lambda", 0.5, "--condition-cap", 10, "--out", tmp_path / "m.json", check_status=(0, 1))
    from_cli = cl1.Metric.load(tmp_path / "m.json")
    mine = cl1.Metric.synthesize("dubins_car", lambda_=0.5, condition_cap=10.0)
    assert mine.contraction_rate == 0.5
    assert mine.w_bounds == from_cli.w_bounds
    xs = states(mine, 6)
    np.testing.assert_array_equal(mine.eval(xs)[0], from_cli.eval(xs)[0])
    np.testing.assert_array_equal(mine.eval(xs)[1], from_cli.eval(xs)[1])


def test_synthesize_from_a_world_follows_its_metric_section(repo):
    world = cl1.World.load(repo / "worlds/dubins_forest.toml")
    assert world.check()["metric"] == "synthesize"
    first, second = cl1.Metric.synthesize(world), cl1.Metric.synthesize(world)
    assert first.contraction_rate == 0.5  # the forest's `lambda = 0.5`
    lo, hi = first.w_bounds
    assert hi / lo <= 10.0 * (1 + 1e-9)  # its `condition_cap = 10.0`
    xs = states(first, 4)
    np.testing.assert_array_equal(first.eval(xs)[0], second.eval(xs)[0])
    with pytest.raises(cl1.BadInput, match="leave lambda_"):
        cl1.Metric.synthesize(world, lambda_=1.0)
    with pytest.raises(cl1.BadInput, match="no_such_system"):
        cl1.Metric.synthesize("no_such_system")
