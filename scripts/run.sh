#!/usr/bin/env bash
# One command: set up .venv (first time) and run the main job.
# Usage: bash scripts/run.sh [px4-smc arguments...]   (default: the main job)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
cd "$here"
if [ "$#" -eq 0 ]; then
  set -- fly --scenario step --controller smc
fi
exec px4-smc "$@"
