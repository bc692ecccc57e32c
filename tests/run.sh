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
# The accessibility tests inject axe-core from the npm package pinned in tests/browser/node (never a CDN).
if [ ! -f tests/browser/node/node_modules/axe-core/axe.min.js ]; then
  if command -v npm >/dev/null 2>&1; then
    (cd tests/browser/node && npm ci --silent --no-audit --no-fund >/dev/null) \
      || echo "tests/run.sh: npm ci in tests/browser/node failed: the accessibility tests will fail" >&2
  else
    echo "tests/run.sh: npm is missing: the accessibility tests (axe-core) will fail" >&2
  fi
fi
# The DEM tests run a small YADE assembly where Debian's yade can be installed (as root); they
# skip with one line where it cannot.
if ! command -v yade >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends yade >/dev/null \
      || echo "tests/run.sh: yade could not be installed: the DEM run tests skip" >&2
  else
    echo "tests/run.sh: yade is missing and cannot be installed here (not root): the DEM run tests skip" >&2
  fi
fi
# The answers' tests (tests/app/test_answers.py) use a real PostgreSQL where Debian's can be
# installed and started (as root): role rpam, database rpam_test on 127.0.0.1:5432
# (RPAM_TEST_POSTGRES_URL); elsewhere they skip with one line.
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  if ! command -v pg_ctlcluster >/dev/null 2>&1; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends postgresql >/dev/null \
      || echo "tests/run.sh: postgresql could not be installed: the PostgreSQL answers tests skip" >&2
  fi
  if command -v pg_ctlcluster >/dev/null 2>&1; then
    pg_lsclusters -h 2>/dev/null | awk 'NR==1 {print $1, $2}' | while read -r ver name; do
      pg_ctlcluster "$ver" "$name" start >/dev/null 2>&1 || true
    done || true
    su postgres -c "psql -qtAc \"SELECT 1 FROM pg_roles WHERE rolname = 'rpam'\"" 2>/dev/null | grep -q 1 \
      || su postgres -c "psql -qc \"CREATE ROLE rpam LOGIN PASSWORD 'rpam'\"" >/dev/null 2>&1 || true
    su postgres -c "psql -qtAc \"SELECT 1 FROM pg_database WHERE datname = 'rpam_test'\"" 2>/dev/null | grep -q 1 \
      || su postgres -c "createdb -O rpam rpam_test" >/dev/null 2>&1 || true
  fi
fi
# The compatibility job (issue 31): a venv from the package registry with the oldest supported
# Panel/Bokeh/param/HoloViews, no lock (every top-level package pinned, so that the build is the
# same each time; what they pull in is pip's choice), the package installed into it from this
# checkout; tests/compat/ serves the explorer from it (and from the lock with RPAM_PATCHES=off)
# in the same pytest run. The venv is kept between runs (rebuilt when COMPAT_PINS change), the
# package reinstalled into it each run. RPAM_COMPAT=0 skips the job (its tests are then skipped).
COMPAT_PINS=(panel==1.8.0 bokeh==3.7.1 param==2.1.0 holoviews==1.19.0
             numpy==2.4.6 scipy==1.17.1 numba==0.68.1 matplotlib==3.11.2)
compat_venv() {
  local venv=$1 src
  if [ "$(cat "$venv/rpam-compat-pins" 2>/dev/null)" != "${COMPAT_PINS[*]}" ]; then
    rm -rf "$venv"
    "$PY" -m venv "$venv" || return 1
  fi
  # the package from a copy of the checkout's files (pip builds in the source tree: not in this one)
  src=$(mktemp -d) || return 1
  if git ls-files -z --cached --others --exclude-standard >/dev/null 2>&1; then
    git ls-files -z --cached --others --exclude-standard | xargs -0 cp --parents -t "$src" 2>/dev/null || true
  else
    cp -r . "$src"
  fi
  local pip=("$venv/bin/python" -m pip install --quiet --disable-pip-version-check --root-user-action=ignore)
  "${pip[@]}" "${COMPAT_PINS[@]}" "$src[app]" \
    && "${pip[@]}" --no-deps --force-reinstall "$src" \
    && echo "${COMPAT_PINS[*]}" > "$venv/rpam-compat-pins"
  local status=$?
  rm -rf "$src"
  return $status
}
if [ "${RPAM_COMPAT:-1}" != 0 ]; then
  export RPAM_COMPAT_REQUIRED=1  # tests/compat fails (not skips) without the venv
  COMPAT_VENV=${RPAM_COMPAT_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/rpam/compat-venv}
  if compat_venv "$COMPAT_VENV"; then
    export RPAM_COMPAT_PYTHON="$COMPAT_VENV/bin/python"
  else
    echo "tests/run.sh: the compatibility venv ($COMPAT_VENV: ${COMPAT_PINS[*]}) could not be built" >&2
  fi
fi
exec "$PY" -m pytest "$@"
