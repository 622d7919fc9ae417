#!/usr/bin/env bash
# The main job. Runs scripts/setup.sh first (quick when already done).
# Today: the tactile pipeline as a node graph on scripted contact streams, printing touch states.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh" > "$ROOT/.setup-last.log" 2>&1 || { cat "$ROOT/.setup-last.log"; exit 1; }
source "$ROOT/scripts/env.sh"
exec python -m affordance_ros.tools.tactile_demo "$@"
