#!/bin/sh
# Times `cl1 learn --fit --restarts 5` (release binary, single-threaded OpenBLAS) on every set
# of framework/tests/gp_reference/ and prints one Markdown row per set next to scikit-learn's
# numbers from reference.json: set, N × d, scikit-learn LML, cl1 LML, cl1 time, scikit-learn time.
# The start matches scikit-learn's initial kernel (σ_f = ℓ = σ = 1).
# Usage: cargo build --release && tools/gp_reference/time_cl1.sh
set -eu
export OPENBLAS_NUM_THREADS=1
root=$(cd "$(dirname "$0")/../.." && pwd)
dir="$root/framework/tests/gp_reference"
bin="$root/target/release/cl1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for name in $(python3 -c "import json,sys; print(' '.join(s['name'] for s in json.load(open(sys.argv[1]))['sets']))" "$dir/reference.json"); do
    start=$(date +%s.%N)
    "$bin" learn --inputs "$dir/$name.inputs.csv" --targets "$dir/$name.targets.csv" --fit --restarts 5 \
        --signal-std 1 --lengthscales 1 --noise-std 1 --hyper-out "$tmp/H.json" > /dev/null
    end=$(date +%s.%N)
    python3 - "$dir/reference.json" "$name" "$tmp/H.json" "$start" "$end" <<'PY'
import json, sys
ref = next(s for s in json.load(open(sys.argv[1]))["sets"] if s["name"] == sys.argv[2])
h = json.load(open(sys.argv[3]))["outputs"][0]
t = float(sys.argv[5]) - float(sys.argv[4])
sk = ref["sklearn"]
print(f"| `{ref['name']}` | {ref['points']} × {ref['inputs']} | {sk['log_marginal_likelihood']:.3f} | "
      f"{h['log_marginal_likelihood']:.3f} | {t:.2f} s | {sk['fit_seconds']:.2f} s |")
PY
done
