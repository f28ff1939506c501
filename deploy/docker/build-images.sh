#!/usr/bin/env bash
# `make images`: the base image (offline, debootstrap), the wheelhouse (host-built) and the stack's image,
# tagged with the git revision and `latest`. Cached layers: after a code change only the last layers rebuild.
#   BASE=robotstack-base:bookworm (default; built here) or any Debian bookworm image where a registry is reachable
#   IMAGE=robotstack  REV=<tag> (default: git describe)  NO_CACHE=1 (rebuild every layer)  FLASH=1 (the firmware-flashing image instead, flash.Dockerfile)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
base=${BASE:-robotstack-base:bookworm}
image=${IMAGE:-robotstack}
rev=${REV:-$(git describe --always --dirty --abbrev=12 2>/dev/null || echo unknown)}
now() { date +%s.%N; }
t0=$(now)
if [ "$base" = robotstack-base:bookworm ]; then
  bash "$here/build-base.sh" "$base"
fi
dockerfile=deploy/docker/Dockerfile
name=$image
if [ "${FLASH:-0}" = 1 ]; then
  dockerfile=deploy/docker/flash.Dockerfile
  name=$image-flash
else
  bash "$here/build-wheelhouse.sh"
fi
t1=$(now)
cache=()
[ "${NO_CACHE:-0}" = 1 ] && cache=(--no-cache)
echo "image: building $name:$rev FROM $base"
# the build's steps, each line stamped with the time, in build/docker/build.log
set +e
# (the revision is in the tag only: a --label would add one more step, ~10 s on this machine, to every rebuild)
DOCKER_BUILDKIT=0 docker build -f "$dockerfile" --build-arg BASE="$base" \
  "${cache[@]}" -t "$name:$rev" -t "$name:latest" . 2>&1 \
  | while IFS= read -r line; do printf '%s %s\n' "$(date +%T)" "$line"; done > build/docker/build.log
rc=${PIPESTATUS[0]}
set -e
if [ "$rc" != 0 ]; then tail -40 build/docker/build.log; echo "image: docker build failed (build/docker/build.log)"; exit 1; fi
t2=$(now)
size=$(docker image inspect -f '{{.Size}}' "$name:$rev")
python3 -c 'import sys; n, r, s, a, b, c = sys.argv[1:]; a, b, c = map(float, (a, b, c))
print(f"image: {n}:{r}  {int(s) / 1e6:.0f} MB  (base + wheelhouse {b - a:.1f} s, docker build {c - b:.1f} s, total {c - a:.1f} s)")' \
  "$name" "$rev" "$size" "$t0" "$t1" "$t2"
