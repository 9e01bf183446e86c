"""The Dubins-car forest from Python, notebook style: run it, print the table, plot the tracks.

    pip install maturin numpy matplotlib
    maturin develop --release -m python/Cargo.toml     # or: pip install ./python
    python examples/python/forest.py [RUNS] [SEED]

Writes forest_tracks.png next to where it is run (when matplotlib is installed).
"""

import pathlib
import sys
import time

import cl1

REPO = pathlib.Path(__file__).resolve().parents[2]

# %% The world: checked as `cl1 check` checks it.
world = cl1.World.load(REPO / "worlds" / "dubins_forest.toml")
report = world.check()
print(report["summary"])

# %% Run it: learn → certify → plan → track → report, as `cl1 run --runs RUNS --seed SEED`.
runs = int(sys.argv[1]) if len(sys.argv) > 1 else 4
seed = int(sys.argv[2]) if len(sys.argv) > 2 else world.seed
start = time.perf_counter()
results = world.run(runs=runs, seed=seed)
print(f"{runs} runs per mode, seed {seed}: {time.perf_counter() - start:.1f} s")

# %% The table `cl1 run` prints, from Results.modes() (pandas.DataFrame(results.runs()) has every run).
print(f"\n{'mode':<14} {'ρ [m]':>7} {'success':>9} {'collided':>9} {'max ‖e‖/ρ':>11} {'plan':>10}")
for m in results.modes():
    print(
        f"{m['mode']:<14} {m['rho']:>7.3f} {m['reached_goal']:>5}/{m['runs']:<3} {m['collisions']:>9} "
        f"{m['max_error_over_rho']:>11.3f} {m['plan_status']:>10}"
    )
verdict = "holds" if results.certified_runs_safe else "NOT met (see results.to_dict()['certified_failures'])"
print(f"certified guarantee: {verdict}")

# %% The tracks: each mode's plan and its kept runs, from the returned NumPy arrays.
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot (pip install matplotlib)")
    sys.exit(0)

plans = results.plans()
traces = results.traces()
labels = [m["mode"] for m in results.modes()]
fig, axes = plt.subplots(len(labels), 1, figsize=(9, 2.6 * len(labels)), sharex=True)
for ax, label in zip(axes, labels):
    for t in (t for t in traces if t["mode"] == label):
        ax.plot(t["positions"][:, 0], t["positions"][:, 1], lw=0.8, alpha=0.7)
    p = plans[label]["positions"]
    ax.plot(p[:, 0], p[:, 1], "k--", lw=1.2, label=f"plan ({plans[label]['status']})")
    ax.set_title(label)
    ax.set_aspect("equal")
    ax.legend(loc="upper left", fontsize=7)
axes[-1].set_xlabel("x [m]")
fig.tight_layout()
fig.savefig("forest_tracks.png", dpi=120)
print("wrote forest_tracks.png")
