#!/usr/bin/env bash
# The README's "run" command: builds the release binaries, then launches the default graph inside a
# fresh private network namespace (loopback only). Extra arguments go to `tendon launch`.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# Same flags as scripts/test.sh: one feature resolution, so running after testing (or the reverse)
# rebuilds nothing.
cargo build --release --workspace --bins --tests
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
exec "$ROOT/scripts/in-netns.sh" "$TARGET/release/tendon" launch launch-configs/default.yaml "$@"
