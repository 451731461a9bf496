#!/usr/bin/env bash
# One entry point for a new user on a fresh machine. It creates a virtual environment
# (.venv-<python version>), installs drake_consensus with its test extras into it, and then:
#   bash run.sh reproduce [ARGS]   reproduce the paper's experiments (drake-consensus reproduce ARGS)
#   bash run.sh test [ARGS]        run the test suite (pytest ARGS); `bash run.sh test -m "not slow"` is the fast suite
#   bash run.sh setup              only set up the environment
# PYTHON selects the interpreter (default python3), e.g. PYTHON=python3.12 bash run.sh test.
set -euo pipefail
cd "$(dirname "$0")"

PYTHON="${PYTHON:-python3}"
if ! command -v "$PYTHON" >/dev/null 2>&1; then
  echo "run.sh: interpreter '$PYTHON' not found (set PYTHON=...)" >&2
  exit 2
fi
tag=$("$PYTHON" -c 'import sys; print(f"{sys.version_info[0]}{sys.version_info[1]}")')
VENV="${VENV:-.venv-py$tag}"

if [ ! -x "$VENV/bin/python" ]; then
  echo "run.sh: creating $VENV with $("$PYTHON" --version)" >&2
  "$PYTHON" -m venv "$VENV"
fi
stamp="$VENV/.installed-$(cat pyproject.toml | cksum | cut -d' ' -f1)"
if [ ! -f "$stamp" ]; then
  "$VENV/bin/python" -m pip install --quiet --upgrade pip
  "$VENV/bin/python" -m pip install --quiet -e ".[test]"
  touch "$stamp"
fi

# Graphviz's `dot` renders block diagrams (drake-consensus draw); install it when we can.
if ! command -v dot >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq graphviz) >/dev/null 2>&1 \
      || echo "run.sh: could not install graphviz; diagram rendering will be unavailable" >&2
  else
    echo "run.sh: graphviz 'dot' not found; install it (apt-get install graphviz) to render diagrams" >&2
  fi
fi

export MPLBACKEND="${MPLBACKEND:-Agg}"
command="${1:-test}"
shift || true
case "$command" in
  setup) echo "run.sh: environment ready in $VENV" ;;
  test)
    set +e
    "$VENV/bin/python" -m pytest "$@"
    status=$?
    set -e
    if [ "$status" = 5 ]; then
      echo "run.sh: pytest collected no tests: failing" >&2
      exit 1
    fi
    exit "$status"
    ;;
  reproduce) exec "$VENV/bin/drake-consensus" reproduce "$@" ;;
  *) exec "$VENV/bin/drake-consensus" "$command" "$@" ;;
esac
