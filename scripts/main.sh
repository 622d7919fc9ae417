#!/usr/bin/env bash
# The main job: the whole developmental pipeline in simulation, through the node graph
# (affordance_ros/tools/pipeline.py): Phase I -> primitives -> Phase II -> effect categories ->
# predictor -> live /predict_effect checks -> report, the session recorded to MCAP.
#   scripts/main.sh            default preset, about 20 minutes, output/default/
#   scripts/main.sh --quick    about 12 minutes, output/quick/
#   scripts/main.sh --paper    the paper's sizes (mostly batch mode), about an hour
# Runs scripts/setup.sh first (quick when already done). Other arguments go to the pipeline.
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh" > "$ROOT/.setup-last.log" 2>&1 || { cat "$ROOT/.setup-last.log"; exit 1; }
source "$ROOT/scripts/env.sh"
cd "$ROOT"
exec python -m affordance_ros.tools.pipeline "$@"
