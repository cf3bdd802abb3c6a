#!/usr/bin/env bash
# Pyomo round trip of hybrid-to-nl: sets up a virtual environment with pyomo
# (once; reused while it still imports), builds the executable, and runs
# pyomo_roundtrip.py against it. Self-contained and idempotent; exits non-zero
# on any failure.
#
# Environment: HYBRID_TO_PEERS_VENV overrides the venv location
# (default: <cargo target dir>/peers-venv).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"

target_dir="$(cargo metadata --format-version 1 --no-deps \
  | python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
venv="${HYBRID_TO_PEERS_VENV:-$target_dir/peers-venv}"

if ! "$venv/bin/python" -c "import pyomo" >/dev/null 2>&1; then
  echo "== creating $venv with pyomo"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check pyomo
fi

echo "== building hybrid-to-nl"
cargo build --quiet -p hybrid-to --bin hybrid-to-nl
export PATH="$target_dir/debug:$PATH"

echo "== Pyomo round trip"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export TMPDIR="$work"
"$venv/bin/python" "$here/pyomo_roundtrip.py"
