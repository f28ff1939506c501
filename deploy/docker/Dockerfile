# The stack's one image for every Python service (each compose service runs a different command), built offline.
#   make images                    (base image, wheelhouse, this file; tagged robotstack:<git revision>)
# (flashing the board from a container: flash.Dockerfile beside this file, `make image-flash`)
#   docker build -f deploy/docker/Dockerfile --build-arg BASE=debian:bookworm-slim .   (where a registry is reachable)
# BASE: any Debian bookworm based image: the local debootstrap one (default), debian:bookworm-slim or
# python:3.11-slim-bookworm. Python packages come only from the host-built wheelhouse (build/docker/wheelhouse,
# deploy/docker/build-wheelhouse.sh): pip never reaches an index from inside. Classic builder (no BuildKit here):
# multi-stage, no RUN --mount. Layers are ordered so a code change rebuilds only the last few.
ARG BASE=robotstack-base:bookworm

# ---- the operating system with Python 3.11 (Debian's, or the public Python image's) -----------------------------
FROM ${BASE} AS os
# on every stage and intermediate image, so `make clean-images` finds them all (and nothing else)
LABEL io.robotstack.image="1"
ARG DEBIAN_FRONTEND=noninteractive
RUN if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then \
      apt-get update -qq && apt-get install -y -qq --no-install-recommends python3 python3-venv >/dev/null \
      && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin; fi \
 && python3 -c 'import sys; assert sys.version_info[:2] == (3, 11), "the wheelhouse is for CPython 3.11, not " + sys.version'

# ---- Python packages, offline, into /opt/venv (the wheels themselves stay out of the final image) ---------------
FROM os AS deps
COPY build/docker/wheelhouse /wheels
# then no pip, no test folders; and every installed package must import (a wheel missing a shared library fails
# the build, not the robot)
RUN python3 -m venv /opt/venv \
 && /opt/venv/bin/pip install --disable-pip-version-check --no-index --find-links /wheels --no-cache-dir -q \
      -r /wheels/requirements.txt \
 && (/opt/venv/bin/pip uninstall -y -q pip setuptools 2>/dev/null || true) \
 && find /opt/venv/lib/python3.11/site-packages -mindepth 2 -type d -name tests -prune -exec rm -rf {} + \
 && /opt/venv/bin/python -c 'import importlib, importlib.metadata as md; \
[importlib.import_module(t) for t in sorted(md.packages_distributions()) if not t.startswith("_") and "." not in t]'

# ---- the firmware core as a host library: the Arduino stand-in inside the simulator ------------------------------
FROM os AS native
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends gcc libc6-dev make >/dev/null \
 && rm -rf /var/lib/apt/lists/*
COPY firmware/ /src/firmware/
RUN make -s -C /src/firmware standin

# ---- the service image ---------------------------------------------------------------------------------------------
FROM os
# a non-root user; dialout for the Arduino's serial device, plugdev and video for the camera's USB device
ARG UID=1000
RUN (getent group robot || groupadd -g "$UID" robot) >/dev/null \
 && useradd -u "$UID" -g robot -G dialout,plugdev,video -m -d /home/robot -s /bin/bash robot \
 && mkdir -p /var/lib/robot/maps /var/lib/robot/recordings /var/lib/robot/missions /var/lib/robot/gateway \
 && chown -R robot:robot /var/lib/robot \
 && printf '#!/opt/venv/bin/python\nimport sys\nfrom robotctl.__main__ import main\nsys.exit(main())\n' \
      > /usr/local/bin/robotctl && chmod 755 /usr/local/bin/robotctl
COPY --from=deps /opt/venv /opt/venv
COPY --from=native /src/firmware/build/libboardcore.so /opt/robotstack/firmware/build/libboardcore.so
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONPATH=/opt/robotstack/services:/opt/robotstack/proto/python \
    PYTHONUNBUFFERED=1 \
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
    NUMBA_CACHE_DIR=/home/robot/.cache/numba \
    ROBOT_DATA=/var/lib/robot
WORKDIR /home/robot
CMD ["python", "-m", "router"]
# the code last, in as few steps as possible: a code change rebuilds only these (each step costs a commit)
COPY deploy/robot.yaml deploy/stack.yaml /opt/robotstack/deploy/
COPY deploy/ir/ /opt/robotstack/deploy/ir/
COPY deploy/zenoh/ /opt/robotstack/deploy/zenoh/
COPY proto/python/ /opt/robotstack/proto/python/
COPY services/ /opt/robotstack/services/
# byte-compiled as root (the code stays read-only to the services); the entry points import
RUN python -m compileall -q -j 0 /opt/robotstack/services /opt/robotstack/proto/python \
 && python -c 'import robotctl.__main__, runtime.healthcheck, router'
USER robot
