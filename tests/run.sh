#!/usr/bin/env bash
# The whole test suite, on a fresh machine as on ours: installs what it needs, then runs pytest.
#   bash tests/run.sh            (extra arguments go to pytest, e.g. -k table1)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
# with the lock (constraints.txt, python tools/lock.py): the suite runs on the locked versions
"$PY" -m pip install --quiet --disable-pip-version-check --root-user-action=ignore -c constraints.txt -e '.[test]'
# Browser tests drive Debian's chromium (never a downloaded browser).
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium >/dev/null
  else
    echo "tests/run.sh: chromium is missing and cannot be installed here (not root): browser tests will fail" >&2
  fi
fi
exec "$PY" -m pytest "$@"
