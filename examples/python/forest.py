"""The Dubins-car forest from Python, notebook style: run it, print the table, plot the tracks.

    pip install maturin numpy matplotlib
    maturin develop --release -m python/Cargo.toml     # or: pip install ./python
    python examples/python/forest.py [RUNS] [SEED]

Writes forest_tracks.png next to where it is run (when matplotlib is installed).
"""

import math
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
bounds_min, bounds_max = report["world"]["bounds_min"], report["world"]["bounds_max"]
goal = report["goal"]
fig, ax = plt.subplots(figsize=(11, 5))
for colour, label in zip(plt.rcParams["axes.prop_cycle"].by_key()["color"], labels):
    p = plans[label]["positions"]
    ax.plot(p[:, 0], p[:, 1], "--", color=colour, lw=1.4, label=f"{label}: plan ({plans[label]['status']})")
    for t in (t for t in traces if t["mode"] == label):
        ax.plot(t["positions"][:, 0], t["positions"][:, 1], color=colour, lw=0.7, alpha=0.6)
for shape in report["world"]["shapes"]:  # each obstacle as the world file writes it
    kind = shape["shape"]
    if kind == "circle":
        ax.add_patch(plt.Circle(shape["center"], shape["radius"], color="0.5"))
    elif kind == "box":
        (cx, cy), (hx, hy), angle = shape["center"], shape["half_extents"], shape.get("angle", 0.0)
        corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        c, s = math.cos(angle), math.sin(angle)
        ax.add_patch(plt.Polygon([(cx + c * x - s * y, cy + s * x + c * y) for x, y in corners], color="0.5"))
    elif kind == "polygon":
        ax.add_patch(plt.Polygon(shape["vertices"], color="0.5"))
    elif kind == "wall":
        xs, ys = zip(*shape["points"])
        ax.plot(xs, ys, color="0.5", lw=3)
ax.add_patch(plt.Circle(goal["position"], goal["radius"], color="green", alpha=0.3, label="goal"))
ax.set_xlim(bounds_min[0], bounds_max[0])
ax.set_ylim(bounds_min[1], bounds_max[1])
ax.set_aspect("equal")
ax.set_xlabel("x [m]")
ax.set_ylabel("y [m]")
ax.set_title(f"{world.name}: plans (dashed) and tracked runs, {runs} per mode, seed {seed}")
ax.legend(loc="lower left", fontsize=7)
fig.tight_layout()
fig.savefig("forest_tracks.png", dpi=120)
print("wrote forest_tracks.png")
