#!/usr/bin/env bash
# Peer comparisons (nominal.py: the decoupled `nominal`; coupled.py: `paper-coupled` on the
# coupled robot): makes its own virtual environment, installs NumPy and Numba from PyPI,
# builds supertwist, checks the peers' metrics against supertwist's and times all of them in
# the same run. Usage: bench/peers/run.sh [--skip-numpy]  (plain NumPy takes minutes)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$here/../.."
cargo build --release --manifest-path "$repo/Cargo.toml" -p supertwist
if [ ! -x "$here/.venv/bin/python" ]; then
    python3 -m venv "$here/.venv"
    "$here/.venv/bin/pip" install --quiet numpy numba
fi
cd "$here"
"$here/.venv/bin/python" nominal.py "$repo/target/release/supertwist" "$@"
"$here/.venv/bin/python" coupled.py "$repo/target/release/supertwist"
