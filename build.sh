#!/usr/bin/env bash
# prhts main entry point.
#   ./build.sh        install everything into .venv, build the FMUs into build/fmu/, the
#                     coupled system into build/PRHTS.ssp, and run the default sweep:
#                     results/bifurcation_Omega.png (co-simulation engine, 41 points)
#   ./build.sh test   install everything, lint, build the FMUs and run the test suite
set -euo pipefail
cd "$(dirname "$0")"

PY=${PYTHON:-python3}
# the ecos co-simulation host (ecospy, used by the interop tests) needs Intel TBB
if ! ldconfig -p | grep -q 'libtbb.so.12'; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null
    else
        echo "warning: libtbb12 is missing (the ecos interop test needs it): apt-get install libtbb12" >&2
    fi
fi
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e ".[test]"

case "${1:-main}" in
    main)
        .venv/bin/python -m fmu.build --dest build/fmu
        .venv/bin/python -m orchestration.cosim.system --fmu-dir build/fmu --out build/PRHTS.ssp
        .venv/bin/python -m orchestration.sweep --param Omega --range 1.0 1.6 --points 41 \
            --transient 400 --record 100 --out results/Omega_sweep_cosim.nc \
            --figure results/bifurcation_Omega.png
        ;;
    test)
        .venv/bin/ruff check .
        .venv/bin/ruff format --check .
        .venv/bin/python -m fmu.build --dest build/fmu
        .venv/bin/python -m orchestration.cosim.system --fmu-dir build/fmu --out build/PRHTS.ssp
        .venv/bin/python -m pytest "${@:2}"
        ;;
    *)
        echo "usage: ./build.sh [test [pytest args...]]" >&2
        exit 2
        ;;
esac
