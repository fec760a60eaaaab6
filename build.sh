#!/usr/bin/env bash
# prhts main entry point.
#   ./build.sh        install everything into .venv, build the FMUs into build/fmu/
#   ./build.sh test   install everything, lint, build the FMUs and run the test suite
set -euo pipefail
cd "$(dirname "$0")"

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e ".[test]"

case "${1:-main}" in
    main)
        .venv/bin/python -m fmu.build --dest build/fmu
        ;;
    test)
        .venv/bin/ruff check .
        .venv/bin/ruff format --check .
        .venv/bin/python -m fmu.build --dest build/fmu
        .venv/bin/python -m pytest "${@:2}"
        ;;
    *)
        echo "usage: ./build.sh [test [pytest args...]]" >&2
        exit 2
        ;;
esac
