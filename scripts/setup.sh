#!/usr/bin/env bash
# Idempotent set-up: LIGGGHTS from Debian and a pinned Python virtual environment in .venv.
# Called by `make demo` and `make test`; safe to run any number of times.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v liggghts >/dev/null 2>&1 || need_apt+=(liggghts)
command -v stdbuf   >/dev/null 2>&1 || need_apt+=(coreutils)
if [ ${#need_apt[@]} -gt 0 ]; then
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    echo "setup: installing ${need_apt[*]} from Debian (without recommends: they pull in ParaView)"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need_apt[@]}"
fi

PYTHON=${PYTHON:-python3}
stamp=.venv/.installed
# the compiled dump parser is part of the install: its source and build file count too
want=$(cat requirements.lock pyproject.toml setup.py postproc/io/_fastparse.c | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "setup: creating .venv with the pinned dependencies of requirements.lock"
    [ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -r requirements.lock
    .venv/bin/python -m pip install -q --no-deps -e .
    echo "$want" > "$stamp"
fi
if ! .venv/bin/python -c "from postproc.io.dump import fast_parser_available as f; raise SystemExit(not f())" 2>/dev/null; then
    echo "setup: warning: the compiled dump parser is not built; postproc uses its numpy/pandas parser (same tables, slower)" >&2
fi
