#!/usr/bin/env bash
# The main job. Runs scripts/setup.sh first (quick when already done). Today, as node graphs:
#   1. the tactile pipeline on scripted contact streams (tactile_demo), then
#   2. the simulated cell: perception of the trial object and swing-hand trials (cell_demo).
# Arguments go to the cell demo (e.g. --quick: only the grasp and the hit trial).
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh" > "$ROOT/.setup-last.log" 2>&1 || { cat "$ROOT/.setup-last.log"; exit 1; }
source "$ROOT/scripts/env.sh"
status=0
python -m affordance_ros.tools.tactile_demo || status=1
echo
python -m affordance_ros.tools.cell_demo "$@" || status=1
exit $status
