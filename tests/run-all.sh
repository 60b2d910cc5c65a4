#!/usr/bin/env bash
# Every test of hcas: formatting, lints and rustdoc links, the Rust workspace's unit and
# integration tests, the hcas_msgs ROS 2 package built with the real rosidl pipeline, and
# the Python checks against it. This is the README's test command; .ci/run calls it.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"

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
echo "== ROS 2 Python stack and hcas_msgs (rosidl)"
bash tests/interop/setup.sh
# shellcheck disable=SC1091
source build/interop-env.sh
echo "== pytest tests/interop, inside a private loopback-only network namespace (rclpy against running nodes)"
bash tests/netns.sh "${HCAS_VENV:-$ROOT/.venv}/bin/python" -m pytest tests/interop -q
