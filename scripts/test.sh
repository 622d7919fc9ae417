#!/usr/bin/env bash
# The test command: setup with the cluster extra (quick when done; the suite tests the Ray
# backend) -> ruff -> import layers -> pytest. Extra arguments go to pytest.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh" --cluster
source "$ROOT/scripts/env.sh"
cd "$ROOT"
echo "== ruff check"
ruff check .
echo "== lint-imports"
lint-imports --no-cache
echo "== pytest"
exec python -m pytest "$@"
