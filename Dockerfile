# The rpam explorer:  docker build -t rpam . && docker run -p 5006:5006 rpam
# then open http://localhost:5006/ . Serving another host name? Set the websocket origin:
#   docker run -p 8080:5006 -e RPAM_ALLOW_ORIGIN=example.org:8080 rpam
# It runs with a read-only root filesystem (all it writes at run time goes under /tmp):
#   docker run --read-only --tmpfs /tmp -p 5006:5006 -e RPAM_ALLOW_ORIGIN=localhost:5006 rpam
# More (reverse proxy, processes, sessions): docs/deployment.md
#
# Two stages: the first builds rpam's wheel (rpam and the explorer, rpam_explorer) from the
# source; the second installs that wheel with the [app] extra at the locked versions
# (constraints.txt, made by python tools/lock.py) and runs the installed command.
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md LICENSE ./
COPY rpam ./rpam
COPY app ./app
RUN pip wheel --no-cache-dir --disable-pip-version-check --no-deps --wheel-dir /wheels .

FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    RPAM_ADDRESS=0.0.0.0 \
    RPAM_PORT=5006 \
    RPAM_ALLOW_ORIGIN=localhost:5006,127.0.0.1:5006 \
    RPAM_NUM_PROCS=1

# a non-root user runs the server; its home is /tmp (see the ENV after USER)
RUN useradd --no-create-home --home-dir /tmp --uid 10001 --shell /usr/sbin/nologin rpam

WORKDIR /srv/rpam
# the built wheel, installed with pip (not a checkout), with the app's extra (panel, bokeh,
# param, holoviews, matplotlib for the Element tab's GIFs) at the locked versions
COPY constraints.txt ./
COPY --from=build /wheels /wheels
RUN pip install -c constraints.txt "$(ls /wheels/rpam-*.whl)[app]" && rm -r /wheels

USER rpam
# Run time writes only under /tmp, so the root filesystem can be read-only (--read-only
# --tmpfs /tmp). Measured by serving sessions on a read-only tree: the one writer is numba's
# compile cache (if even /tmp is unwritable it compiles in memory); Panel and Bokeh write
# nothing; matplotlib (a GIF of the Element tab, drawn in a worker process) keeps its font
# cache in MPLCONFIGDIR and the GIF's temporary files in /tmp; HOME and the XDG dirs point
# at /tmp in case a library looks for a cache or config there.
ENV HOME=/tmp \
    XDG_CACHE_HOME=/tmp/.cache \
    XDG_CONFIG_HOME=/tmp/.config \
    MPLCONFIGDIR=/tmp/matplotlib \
    NUMBA_CACHE_DIR=/tmp/numba-cache
EXPOSE 5006

# /liveness is panel serve's --liveness endpoint (set in app/rpam_explorer/serving/__init__.py)
HEALTHCHECK --interval=30s --timeout=5s --start-period=40s --retries=3 \
  CMD ["python", "-c", "import os, sys, urllib.request; u = 'http://127.0.0.1:%s/liveness' % os.environ.get('RPAM_PORT', '5006'); sys.exit(0 if urllib.request.urlopen(u, timeout=4).status == 200 else 1)"]

# the installed command: panel serve on 0.0.0.0 (RPAM_ADDRESS) with --liveness, the allowed
# websocket origin from RPAM_ALLOW_ORIGIN, and TCP_NODELAY on the websockets: see
# app/rpam_explorer/serving/__init__.py (installed as rpam_explorer.serving)
CMD ["rpam", "explore"]
