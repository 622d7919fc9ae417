#!/usr/bin/env bash
# The main job: the whole developmental pipeline in simulation, through the node graph
# (affordance_ros/tools/pipeline.py): Phase I -> primitives -> Phase II -> effect categories ->
# predictor -> live /predict_effect checks -> report, the session recorded to MCAP.
#   scripts/main.sh            default preset, about 15 minutes, output/default/
#   scripts/main.sh --quick    about 12 minutes, output/quick/
#   scripts/main.sh --paper    the paper's sizes (mostly batch mode), about an hour
# Runs scripts/setup.sh first (quick when already done), its progress on the console and in
# .setup-last.log. Other arguments go to the pipeline.
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh" 2>&1 | tee "$ROOT/.setup-last.log"
if [ "${PIPESTATUS[0]}" -ne 0 ]; then
  echo "setup failed (the lines above; also in $ROOT/.setup-last.log and $ROOT/log/setup-*.txt)" >&2
  exit 1
fi
source "$ROOT/scripts/env.sh"
cd "$ROOT"
exec python -m affordance_ros.tools.pipeline "$@"
