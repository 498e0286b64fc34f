#!/usr/bin/env bash
# The project's one test command (README): the Rust tests, then the Python package's tests
# in a virtual environment this script makes from PyPI with pinned versions
# (python/requirements-test.txt), against the debug binaries `cargo test` built.
#   SWARMLAB_VENV   the virtual environment's folder [default: .venv]
#   CARGO_TARGET_DIR  where cargo builds, as for cargo itself [default: target]
set -euo pipefail
cd "$(dirname "$0")"

echo "== cargo test --workspace"
cargo test --workspace

echo "== Python tests (python/tests, pytest)"
# The binaries the Python tests start: the debug build the Rust tests made for themselves
# (the same packages as tests/src/lib.rs builds, so the same features: a no-op).
cargo build --bins -p swarmlab-world-server -p swarmlab-robot-agent -p swarmlab-cli --example my_agent
target="${CARGO_TARGET_DIR:-target}"
venv="${SWARMLAB_VENV:-.venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" || {
    echo "test.sh: python3 -m venv failed; on Debian or Ubuntu: apt-get install -y python3-venv" >&2
    exit 1
  }
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation ./python
SWARMLAB_BIN_DIR="$(cd "$target/debug" && pwd)" "$venv/bin/python" -m pytest python/tests
