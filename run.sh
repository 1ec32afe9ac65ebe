#!/usr/bin/env bash
# Install (first time only) and run adcs-verify: bash run.sh scenarios/canx45_slew90.yaml --out out/
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$root/scripts/ensure_env.sh"
exec "$root/.venv/bin/adcs-verify" "$@"
