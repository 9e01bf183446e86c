"""`cl1.World` against the `cl1` command line on the shipped worlds: the same results.json,
certificate.json and plan for the same seed and runs; determinism by seed; the error
mapping."""

import csv
import json
import threading
import time

import numpy as np
import pytest

import cl1

FOREST = "worlds/dubins_forest.toml"
SEED = 5


@pytest.fixture(scope="module")
def forest(repo):
    return cl1.World.load(repo / FOREST)


@pytest.fixture(scope="module")
def forest_results(forest):
    start = time.perf_counter()
    results = forest.run(runs=2, seed=SEED)
    print(f"World.run(runs=2) of {FOREST}: {time.perf_counter() - start:.2f} s")
    return results


def test_run_gives_the_results_json_of_cl1_run(repo, cli, forest_results, tmp_path):
    out = tmp_path / "out"
    start = time.perf_counter()
    cli("run", FOREST, "--runs", 2, "--seed", SEED, "--out", out, "--quiet", check_status=(0, 1))
    print(f"cl1 run --runs 2: {time.perf_counter() - start:.2f} s")
    text = (out / "results.json").read_text()
    assert forest_results.to_json() == text
    assert forest_results.to_dict() == json.loads(text)


def test_runs_are_the_rows_of_results_json(forest_results):
    doc = forest_results.to_dict()
    rows = forest_results.runs()
    expected = [(m["label"], r) for m in doc["modes"] for r in m["runs"]]
    assert len(rows) == len(expected) == 2 * len(doc["modes"])
    for row, (label, run) in zip(rows, expected):
        assert row["mode"] == label
        for key, value in run.items():
            assert row[key] == value, key
    modes = forest_results.modes()
    assert [m["mode"] for m in modes] == [m["label"] for m in doc["modes"]]
    for m, d in zip(modes, doc["modes"]):
        assert m["max_error_over_rho"] == d["summary"]["max_error_over_rho"]
        assert m["rho"] == d["rho"]


def test_plans_and_traces_are_arrays_of_the_run(forest, forest_results):
    n = forest.check()["system"]["state_dim"]
    plans = forest_results.plans()
    doc = forest_results.to_dict()
    for p in doc["plans"]:
        plan = plans[p["mode"]]
        assert plan["status"] == p["status"]
        k = len(plan["times"])
        assert plan["states"].shape == (k, n)
        assert plan["positions"].shape == (k, 2)
        assert plan["times"][-1] - plan["times"][0] == pytest.approx(p["duration"], rel=1e-12)
    traces = forest_results.traces()
    assert traces, "the default trace selection keeps the first runs of every mode"
    for t in traces:
        run = next(r for r in forest_results.runs() if r["mode"] == t["mode"] and r["index"] == t["index"])
        assert t["states"].shape == (len(t["times"]), n)
        # The trace starts at x0 (its heading wrapped to (−π, π], which may move the last bit).
        np.testing.assert_allclose(t["states"][0], run["x0"], rtol=1e-14, atol=1e-15)
        assert t["errors"].max() == pytest.approx(run["max_error"], rel=1e-12)


def test_run_is_determined_by_the_seed(forest, forest_results):
    again = forest.run(runs=2, seed=SEED, jobs=1)
    assert again.to_json() == forest_results.to_json()
    other = forest.run(runs=2, seed=SEED + 1, modes=["cl1"])
    x0 = [r["x0"] for r in other.runs()]
    assert x0 != [r["x0"] for r in forest_results.runs() if r["mode"] == "cl1"]
    assert [r["mode"] for r in other.runs()] == ["cl1", "cl1"]
    # The overrides were for those calls only.
    assert forest.seed == forest.check()["seed"] != SEED + 1


def test_certify_gives_the_certificate_json_of_cl1_certify(repo, cli, forest, tmp_path):
    cli("certify", FOREST, "--out", tmp_path)
    expected = json.loads((tmp_path / "certificate.json").read_text())
    assert forest.certify() == expected
    # Issue 29: each certificate says it covers the sampled-data loop as it runs, what it
    # does not prove yet and what its probability is over.
    for c in expected["certificates"]:
        assert c["covers"] == "sampled_data"
        assert "predictor_hold" not in c["uncounted"]
        assert "reference_between_knots" in c["uncounted"]
        assert "Assumption 4" in c["probability"]


def test_plan_gives_the_plan_of_cl1_plan(cli, forest, tmp_path):
    cli("plan", FOREST, "--out", tmp_path / "plan", check_status=(0, 1))
    summary = json.loads((tmp_path / "plan" / "plan.json").read_text())
    plan = forest.plan()
    mine = dict(plan["summary"])
    # Wall-clock solve time: the one field that is not a function of the world file.
    mine.pop("time"), summary.pop("time")
    assert mine == summary
    assert plan["status"] == summary["status"]
    with open(tmp_path / "plan" / "plan.csv") as f:
        rows = list(csv.reader(f))
    values = np.array([[float(v) for v in r] for r in rows[1:]])
    n = plan["states"].shape[1]
    np.testing.assert_array_equal(plan["times"], values[:, 0])
    np.testing.assert_array_equal(plan["states"], values[:, 1 : 1 + n])
    np.testing.assert_array_equal(plan["inputs"], values[:, 1 + n :])


def test_check_reports_what_cl1_check_prints(cli, repo, monkeypatch):
    monkeypatch.chdir(repo)  # the summary names the file as it was given
    printed = cli("check", FOREST).stdout
    report = cl1.World.load(FOREST).check()
    assert printed.startswith(report["summary"])
    assert report["commands"] == ["render", "plan", "certify", "run"]
    assert report["missing"] == {}
    assert report["system"]["name"] == "dubins_car"
    assert report["sections"] == {
        "truth": True,
        "metric": True,
        "learning": True,
        "controller": True,
        "planner": True,
    }
    assert cl1.check(FOREST) == report
    tomllib = pytest.importorskip("tomllib")  # Python ≥ 3.11
    with open(FOREST, "rb") as f:
        written = tomllib.load(f)["world"]["obstacles"]
    assert len(report["world"]["shapes"]) == report["world"]["obstacles"] == len(written)
    for shape, obstacle in zip(report["world"]["shapes"], written):
        assert {k: v for k, v in shape.items() if k in obstacle} == obstacle


def test_a_bad_world_file_is_bad_input_naming_file_and_line(cli, repo, tmp_path):
    text = (repo / FOREST).read_text()
    bad = text.replace("seed = 7", 'seed = "seven"', 1)
    assert bad != text
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    line = next(i for i, l in enumerate(bad.splitlines(), 1) if l.startswith("seed ="))
    with pytest.raises(cl1.BadInput) as err:
        cl1.World.load(path)
    message = str(err.value)
    assert message.startswith(f"{path}:{line}:")
    assert isinstance(err.value, ValueError)
    # The command line's message, word for word, and its exit status 2.
    done = cli("check", path, check_status=(2,))
    assert message in done.stderr
    with pytest.raises(cl1.BadInput) as err:
        cl1.World.from_toml(bad, path="inline.toml")
    assert str(err.value).startswith(f"inline.toml:{line}:")


def test_bad_arguments_are_bad_input_before_any_work(forest):
    with pytest.raises(cl1.BadInput, match="invalid setting `runs`: expected at least one run"):
        forest.run(runs=0)
    with pytest.raises(cl1.BadInput, match="unknown mode `nope`"):
        forest.run(modes=["nope"])
    with pytest.raises(cl1.BadInput, match="`jobs`"):
        forest.run(jobs=0)
    with pytest.raises(cl1.BadInput, match="`rho`"):
        forest.plan(rho=-1.0)
    with pytest.raises(cl1.BadInput, match="`suprema`"):
        forest.certify(suprema="guess")
    with pytest.raises(cl1.BadInput, match="experiment.runs|`runs`"):
        forest.run(runs=10**9)


def test_the_gil_is_released_while_running(forest):
    """While a run works in a thread, this thread keeps running Python (it could not if the
    run held the GIL: it would get no tick between the run's start and its end)."""
    done = threading.Event()

    def work():
        try:
            forest.run(runs=1, modes=["cl1"])
        finally:
            done.set()

    worker = threading.Thread(target=work)
    start = time.perf_counter()
    worker.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    elapsed = time.perf_counter() - start
    assert elapsed > 0.2, "the run is too short to tell"
    assert ticks > 0.1 * elapsed / 0.001
