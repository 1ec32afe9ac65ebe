#!/usr/bin/env bash
# Create .venv beside the project and install adcs-verify (with test extras) into it, once.
# Every package at the version pinned in constraints.txt (a fresh machine installs exactly the versions
# the reference results were produced with). Re-installs when pyproject.toml or constraints.txt is newer
# than the install stamp. Run by run.sh and test.sh.
# Says what it is doing on stderr; pip's own chatter about this machine's unused local index
# locations ("Location ... is ignored") and setuptools' editable-install advice (a Python
# warning, silenced with PYTHONWARNINGS) are left out, every error pip reports is kept.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
stamp="$venv/.installed"
say() { printf 'adcs-verify set-up: %s\n' "$1" >&2; }
quiet_pip() {
  { PYTHONWARNINGS=ignore "$venv/bin/python" -m pip "$@" 2>&1; } | { grep -v "^WARNING: Location '.*' is ignored" || true; } >&2
}
constraints="$root/constraints.txt"
if [ ! -f "$stamp" ] || [ "$root/pyproject.toml" -nt "$stamp" ] || [ "$constraints" -nt "$stamp" ]; then
  started=$(date +%s)
  if [ ! -x "$venv/bin/python" ]; then
    say "creating the virtual environment $venv ..."
    python3 -m venv "$venv"
  fi
  say "installing adcs-verify and its dependencies (numpy, scipy, numba, sgp4, ppigrf, matplotlib, pydantic, pytest, hypothesis) into .venv; the first time takes under a minute ..."
  quiet_pip install --quiet --upgrade pip -c "$constraints"
  # uv (pinned in constraints.txt) installs the same pinned versions as pip in half the time (a
  # 2-core machine with empty caches: 26 s against 55 s); pip does it where uv cannot. Bytecode is
  # compiled at install, as pip does: where PYTHONDONTWRITEBYTECODE is set, nothing compiles it
  # later, and every process's imports would take twice as long. No uv cache is kept: it would
  # leave 0.8 GB of unpacked wheels under ~/.cache/uv for an install made once.
  if ! { quiet_pip install --quiet -c "$constraints" uv \
         && "$venv/bin/python" -m uv pip install --quiet --no-cache --compile-bytecode --python "$venv/bin/python" \
              -c "$constraints" -e "$root[test]"; }; then
    say "uv could not install; installing with pip instead ..."
    quiet_pip install --quiet -c "$constraints" -e "$root[test]"
  fi
  touch "$stamp"
  say "installed in $(( $(date +%s) - started )) s; later runs skip this step"
fi
