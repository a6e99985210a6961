#!/usr/bin/env bash
# Build the user guide, gallery and API reference offline; every warning is an error.
# Needs the docs extra: pip install ".[docs]". Output: docs/_build/html/index.html
set -euo pipefail
cd "$(dirname "$0")/.."
export PYTHONPATH="$PWD/src${PYTHONPATH:+:$PYTHONPATH}" MPLBACKEND=Agg
python -m sphinx -W --keep-going -b html docs docs/_build/html "$@"
