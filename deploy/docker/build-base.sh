#!/usr/bin/env bash
# The base image, built offline from Debian's packages: no registry is needed.
#   deploy/docker/build-base.sh [TAG]      (default robotstack-base:bookworm)
# debootstrap (minbase) of Debian bookworm into build/docker/rootfs, then `docker import`. A no-op when the
# image exists already (remove it, or pass REBUILD=1, to rebuild). Where a registry is reachable this step is
# not needed: `make images BASE=debian:bookworm-slim` builds the same Dockerfile FROM a public image.
set -euo pipefail
tag=${1:-robotstack-base:bookworm}
suite=${SUITE:-bookworm}
mirror=${MIRROR:-http://deb.debian.org/debian}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
if [ "${REBUILD:-0}" != 1 ] && docker image inspect "$tag" >/dev/null 2>&1; then
  echo "base: $tag present ($(docker image inspect -f '{{.Size}}' "$tag" | awk '{printf "%.0f MB", $1/1e6}'))"
  exit 0
fi
command -v debootstrap >/dev/null || bash "$root/deploy/install-system-deps.sh" "$here/host-packages.txt"
[ "$(id -u)" -eq 0 ] || { echo "base: debootstrap needs root (sudo $0)"; exit 1; }
dir="$root/build/docker/rootfs-$suite"
rm -rf "$dir"
mkdir -p "$dir"
t0=$(date +%s)
echo "base: debootstrap --variant=minbase $suite from $mirror (about a minute)"
debootstrap --variant=minbase "$suite" "$dir" "$mirror" > "$root/build/docker/debootstrap.log" 2>&1 || {
  tail -20 "$root/build/docker/debootstrap.log"; echo "base: debootstrap failed (log: build/docker/debootstrap.log)"; exit 1; }
# a smaller, quieter image: no apt lists or caches, apt sources pointing at the same mirror
rm -rf "$dir"/var/lib/apt/lists/* "$dir"/var/cache/apt/*.bin "$dir"/var/cache/apt/archives/*.deb
echo "deb $mirror $suite main" > "$dir/etc/apt/sources.list"
tar -C "$dir" -c . | docker import \
  -c 'ENV LANG=C.UTF-8 PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
  -c 'CMD ["/bin/bash"]' -m "debootstrap --variant=minbase $suite $mirror" - "$tag" >/dev/null
rm -rf "$dir"
echo "base: $tag built in $(( $(date +%s) - t0 )) s"
