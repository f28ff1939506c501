#!/usr/bin/env bash
# `make clean-images`: remove the images `make images` made (every revision, the intermediate stages: all carry
# the label io.robotstack.image), the base image, and build/docker. Stops nothing: run `make down` first.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
ids=$( (docker images -aq --filter label=io.robotstack.image; docker images -q --filter reference='robotstack*') | sort -u)
if [ -n "$ids" ]; then
  # tags first (an image with several tags), then the ids, children before parents
  tags=$(docker images --format '{{.Repository}}:{{.Tag}}' --filter reference='robotstack*' | grep -v '<none>' || true)
  [ -z "$tags" ] || docker rmi -f $tags >/dev/null
  for id in $ids; do docker rmi -f "$id" >/dev/null 2>&1 || true; done
fi
left=$( (docker images -aq --filter label=io.robotstack.image; docker images -q --filter reference='robotstack*') | sort -u)
rm -rf "$root/build/docker"
if [ -n "$left" ]; then echo "clean-images: still present (in use by a container?): $left"; exit 1; fi
echo "clean-images: no robotstack image left"
