#!/usr/bin/env bash
# Every test of hcas: formatting, lints and rustdoc links, the Rust workspace's unit and
# integration tests, the DDS tests, every command the docs show (tests/doc-commands.sh),
# the hcas_msgs ROS 2 package built with the real rosidl pipeline, and the Python checks
# against it. This is the README's test command; .ci/run calls it. It checks the system
# dependencies first and says what to install (`.ci/run` installs them).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"

# System dependencies first, before any build: without cmake the osqp-sys build (a
# dev-dependency of the DMPC benchmark) fails minutes in; the DDS tests need ip and
# unshare (tests/netns.sh); the Python tests a Python 3.11 that can make a venv.
apt=() other=()
command -v cmake >/dev/null 2>&1 || apt+=(cmake)
command -v ip >/dev/null 2>&1 || apt+=(iproute2)
command -v unshare >/dev/null 2>&1 || apt+=(util-linux)
# The interpreter tests/interop/setup.sh uses: the venv's once it exists, else $PYTHON.
VENV=${HCAS_VENV:-$ROOT/.venv}
if [[ -x $VENV/bin/python ]]; then py=$VENV/bin/python; else py=${PYTHON:-python3}; fi
if ! command -v "$py" >/dev/null 2>&1; then
  apt+=(python3.11 python3.11-venv)
else
  version=$("$py" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
  if [[ $version != 3.11 ]]; then
    other+=("$py is Python $version; the ROS 2 Kilted wheels of the Python tests need 3.11: apt-get install python3.11 python3.11-venv, then run with PYTHON=python3.11")
  elif [[ $py != "$VENV/bin/python" ]] && ! "$py" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    apt+=(python3.11-venv)
  fi
fi
if ! command -v cargo >/dev/null 2>&1; then
  other+=("cargo is missing: install the Rust toolchain (https://rustup.rs, 1.88 or later)")
else
  cargo fmt --version >/dev/null 2>&1 || other+=("cargo fmt is missing: rustup component add rustfmt")
  cargo clippy --version >/dev/null 2>&1 || other+=("cargo clippy is missing: rustup component add clippy")
fi
if [[ ${#apt[@]} -gt 0 || ${#other[@]} -gt 0 ]]; then
  echo "tests/run-all.sh: missing system dependencies, nothing was built:" >&2
  [[ ${#apt[@]} -gt 0 ]] && echo "  apt-get install ${apt[*]}" >&2
  for line in "${other[@]}"; do echo "  $line" >&2; done
  exit 1
fi
if ! bash tests/netns.sh true; then
  echo "tests/run-all.sh: tests/netns.sh cannot make a private network namespace (as a" >&2
  echo "  non-root user, unprivileged user namespaces must be enabled), so the DDS tests cannot run" >&2
  exit 1
fi

echo "== cargo fmt --check"
cargo fmt --all --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets --quiet -- -D warnings
echo "== cargo doc (broken intra-doc links are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
echo "== cargo test"
cargo test --workspace
echo "== DDS tests (every #[ignore]d test), inside a private loopback-only network namespace"
# One at a time: the launch tests start 26 node processes each, and the realtime one
# measures command gaps.
bash tests/netns.sh cargo test --workspace -- --ignored --test-threads=1
echo "== every command of README.md and docs/ (each inside tests/netns.sh)"
bash tests/doc-commands.sh
echo "== property tests in release: 10^4 cases per fuzz target (cargo test ran 10^3 in debug)"
cargo test --release -p hcas_fuzz --test properties
echo "== ROS 2 Python stack and hcas_msgs (rosidl)"
bash tests/interop/setup.sh
# shellcheck disable=SC1091
source build/interop-env.sh
echo "== pytest tests/interop, inside a private loopback-only network namespace (rclpy against running nodes)"
bash tests/netns.sh "${HCAS_VENV:-$ROOT/.venv}/bin/python" -m pytest tests/interop -q
