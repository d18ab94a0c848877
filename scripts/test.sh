#!/usr/bin/env bash
# One command: set up .venv (first time) and run the whole test suite.
# Usage: bash scripts/test.sh [pytest args...]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
cd "$here"
exec python -m pytest "$@"
