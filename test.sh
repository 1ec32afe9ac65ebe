#!/usr/bin/env bash
# Install (first time only) and run the test suite on every core: bash test.sh [pytest args]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$root/scripts/ensure_env.sh"
cd "$root"
# One worker per core (pytest-xdist), a test file's tests on one worker so that its module
# fixtures fly once, the files in the order tests/conftest.py gives them (the slow ones first);
# later arguments win (bash test.sh -n 0 runs in this process).
exec "$root/.venv/bin/python" -m pytest -n auto --dist loadfile --no-loadscope-reorder "$@"
