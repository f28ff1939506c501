#!/usr/bin/env bash
# The wheelhouse the image installs offline: every runtime package of requirements.lock as a wheel, built on the
# host (containers cannot reach the package index; a robot without internet needs the same).
#   deploy/docker/build-wheelhouse.sh [DIR]        (default build/docker/wheelhouse)
# Writes DIR/requirements.txt (the lock less deploy/docker/dev-only.txt) and the wheels; a no-op when the lock
# and the list have not changed since the last run. The wheels are for the host's CPython minor version, which
# must be the image's (Debian bookworm's python3: 3.11).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/build/docker/wheelhouse}
python=${PYTHON:-python3}
want=${PYTHON_MINOR:-3.11}
have=$($python -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
[ "$have" = "$want" ] || { echo "wheelhouse: $python is $have, the image's Python is $want (set PYTHON=python$want)"; exit 1; }
mkdir -p "$out"
reqs=$(mktemp)
trap 'rm -f "$reqs"' EXIT
dev=$(grep -vE '^\s*(#|$)' "$here/dev-only.txt" | tr 'A-Z_' 'a-z-')
while IFS= read -r line; do
  case "$line" in ''|'#'*|'-e '*) continue ;; esac
  name=$(printf '%s' "${line%%==*}" | tr 'A-Z_' 'a-z-')
  grep -qxF "$name" <<<"$dev" || printf '%s\n' "$line"
done < "$root/requirements.lock" > "$reqs"
if cmp -s "$reqs" "$out/requirements.txt" && [ -f "$out/.complete" ]; then
  echo "wheelhouse: up to date ($(ls "$out"/*.whl | wc -l) wheels, $(du -sh "$out" | cut -f1))"
  exit 0
fi
t0=$(date +%s)
rm -f "$out/.complete"
echo "wheelhouse: $(wc -l < "$reqs") packages from requirements.lock (less dev-only) into $out"
$python -m pip wheel --disable-pip-version-check -q --no-deps -r "$reqs" -w "$out"
# wheels of an older lock go: the image installs exactly what requirements.txt names
cp "$reqs" "$out/requirements.txt"
$python - "$out" <<'PY'
import re, sys
from pathlib import Path
out = Path(sys.argv[1])
norm = lambda s: re.sub(r"[-_.]+", "-", s).lower()
want = {}
for line in (out / "requirements.txt").read_text().splitlines():
    name, ver = line.split("==")
    want[norm(name)] = ver
for whl in out.glob("*.whl"):
    name, ver = whl.name.split("-")[:2]
    if want.get(norm(name)) != ver:
        whl.unlink()
        print(f"wheelhouse: removed stale {whl.name}")
missing = set(want) - {norm(w.name.split("-")[0]) for w in out.glob("*.whl")}
if missing:
    sys.exit(f"wheelhouse: no wheel for {sorted(missing)}")
PY
touch "$out/.complete"
echo "wheelhouse: $(ls "$out"/*.whl | wc -l) wheels, $(du -sh "$out" | cut -f1) in $(( $(date +%s) - t0 )) s"
