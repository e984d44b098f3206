#!/usr/bin/env bash
# Builds the documentation site (mkdocs.yml) into target/site, every warning an error: a
# broken link or anchor, a page of docs/ missing from the nav, a docstring mkdocstrings
# cannot read, a notebook cell that raises (the notebooks run at every build). Then every
# local link of the built HTML is checked (tools/check_site_links.py).
#
# Runs in .venv-native, where `pip install ./python` put the package with its native module
# (tests/run.sh makes it; $REFLEXSTANCE_DOCS_PYTHON for another interpreter), and installs the
# site's tools there (tools/docs-requirements.txt). The ankle notebook loads the packed
# target/fmu/ReflexAnkle.fmu (`cargo run --release -- pack`).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${REFLEXSTANCE_DOCS_PYTHON:-.venv-native/bin/python}
[[ -x $PYTHON ]] || { echo "$PYTHON: make it first (tests/run.sh: python3 -m venv .venv-native; pip install ./python)"; exit 1; }
"$PYTHON" -m pip install --quiet --disable-pip-version-check -r tools/docs-requirements.txt
"$PYTHON" -m ipykernel install --sys-prefix --name python3 >/dev/null
export REFLEXSTANCE_ANKLE_FMU=${REFLEXSTANCE_ANKLE_FMU:-$PWD/target/fmu/ReflexAnkle.fmu}
export NO_MKDOCS_2_WARNING=1  # mkdocs-material announcing its successor
start=$(date +%s)
"$PYTHON" -m mkdocs build --strict --clean --quiet
"$PYTHON" tools/check_site_links.py target/site
echo "site built in $(( $(date +%s) - start )) s: target/site/index.html"
