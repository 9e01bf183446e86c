#!/usr/bin/env python3
"""Sensitivity of the forest experiment to the metric's rate lambda, the drag and the spread.

Writes variants of worlds/dubins_forest.toml (one line changed each), runs
`cl1 run VARIANT --json --quiet --runs R` on each and prints a Markdown table: per variant the
collisions of the two CCM-only baselines, the certified prior tube (rho, rho_position) and
whether every certified run held. The README's sensitivity tables come from this script:

    cargo build --release
    python3 tools/sensitivity.py --runs 100 lambda
    python3 tools/sensitivity.py --runs 100 drag
"""

import argparse
import json
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
FOREST = ROOT / "worlds" / "dubins_forest.toml"
CL1 = ROOT / "target" / "release" / "cl1"


def variant(text: str, pattern: str, replacement: str) -> str:
    new, count = re.subn(pattern, replacement, text, flags=re.MULTILINE)
    if count != 1:
        sys.exit(f"pattern {pattern!r} matched {count} lines of {FOREST}")
    return new


def run(text: str, runs: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        world = pathlib.Path(tmp) / "forest.toml"
        # Relative paths in the world (metrics/) resolve next to the file.
        (pathlib.Path(tmp) / "metrics").symlink_to(ROOT / "worlds" / "metrics")
        world.write_text(text)
        out = subprocess.run(
            [str(CL1), "run", str(world), "--json", "--quiet", "--runs", str(runs),
             "--out", str(pathlib.Path(tmp) / "out")],
            capture_output=True, text=True, env={"OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"},
        )
        if out.returncode not in (0, 1):
            return {"error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed"}
        return json.loads(out.stdout)


def short(text: str, width: int = 90) -> str:
    """One line of at most `width` characters."""
    text = text.replace("|", "/").splitlines()[0]
    return text if len(text) <= width else text[: width - 1] + "…"


def row(label: str, r: dict) -> str:
    if "error" in r:
        return f"| {label} | — | — | — | {short(r['error'])} |"
    modes = {m["label"]: m for m in r["modes"]}

    def collided(name: str) -> str:
        m = modes.get(name)
        if m is None:
            return "—"
        s = m["summary"]
        return f"{s['collisions']}/{s['runs']}"

    cl1 = modes.get("cl1")
    if r["certified_runs_safe"]:
        held = "yes"
    elif r.get("unplanned_modes"):
        held = "no certified plan for " + ", ".join(r["unplanned_modes"])
    else:
        held = "no: " + short("; ".join(r["certified_failures"]))
    tube = f"{cl1['rho']:.3f} / {cl1['rho_position']:.3f}" if cl1 else "—"
    return f"| {label} | {collided('ccm')} | {collided('ccm_own_plan')} | {tube} | {held} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep", choices=["lambda", "drag", "spread"])
    parser.add_argument("--runs", type=int, default=20)
    args = parser.parse_args()
    base = FOREST.read_text()
    if args.sweep == "lambda":
        values = [(lam, cap) for lam in (0.2, 0.5, 1.0) for cap in (3, 10, 30)]
        edit = lambda v: variant(base, r"lambda = [0-9.]+, condition_cap = [0-9.]+",
                                 f"lambda = {v[0]}, condition_cap = {v[1]}")
        head = "λ, w̄/w̲ cap"
    elif args.sweep == "drag":
        values = [0.1, 0.2, 0.3, 0.5, 0.8]
        edit = lambda v: variant(base, r"^coefficient = [0-9.]+", f"coefficient = {v}")
        head = "drag coefficient"
    else:
        values = [0.05, 0.1, 0.15, 0.2]
        edit = lambda v: variant(base, r"^initial_error = \{ position = [0-9.]+",
                                 f"initial_error = {{ position = {v}")
        head = "position spread (m)"
    print(f"| {head} | ccm collided | ccm_own_plan collided | cl1 ρ / ρ_position (m) | certified runs held |")
    print("|---|---|---|---|---|")
    for v in values:
        label = ", ".join(map(str, v)) if isinstance(v, tuple) else str(v)
        print(row(label, run(edit(v), args.runs)), flush=True)


if __name__ == "__main__":
    main()
