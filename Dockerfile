# slipevo: the API, the job worker and the Ray nodes all run this image (docker-compose.yml).
# BASE_IMAGE: any Debian-based image with python3 (>= 3.11), its venv module and apt; the
# official Python image by default. Without a registry, build one from Debian's packages
# (tests/deploy/images/ does: debootstrap, docker import, python3 from apt).
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/slipevo/bin:$PATH

# curl: the health checks of docker-compose.yml
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl \
    && rm -rf /var/lib/apt/lists/*

# The dependencies first, at the versions and hashes of the runtime lock (`make lock` writes it):
# a change of the code reuses this layer.
COPY requirements-lock.txt /src/
RUN python3 -m venv /opt/slipevo \
    && pip install --upgrade pip \
    && pip install --require-hashes -r /src/requirements-lock.txt

# The project as pyproject.toml describes it (its packages and the `slipevo` console script).
COPY pyproject.toml README.md /src/
COPY sim /src/sim
COPY worker /src/worker
COPY service /src/service
COPY clients /src/clients
RUN pip install --no-deps /src && rm -rf /src

# A user of its own; site-packages stays read-only to it. Caches go to a writable folder (also
# for any other uid, `docker run --user`): a JIT compiler's cache (NUMBA_CACHE_DIR) and
# matplotlib's font cache.
RUN useradd --create-home slipevo \
    && mkdir -p /data /var/cache/slipevo/numba /var/cache/slipevo/matplotlib \
    && chown slipevo /data \
    && chmod 1777 /var/cache/slipevo/numba /var/cache/slipevo/matplotlib
ENV SLIPEVO_DATA_DIR=/data \
    NUMBA_CACHE_DIR=/var/cache/slipevo/numba \
    MPLCONFIGDIR=/var/cache/slipevo/matplotlib
USER slipevo
WORKDIR /data

# Warm-up, as the image's user: one small evaluation runs the kernel (a check that the installed
# package works) and fills the caches above, so a compiled kernel is compiled here, once.
RUN slipevo evaluate --mode online --genome baseline --angles 60:80:2 --stiffness 10000:40000:2 \
    --t-max 1 --json > /dev/null

EXPOSE 8000
# The schema first (a new database gets its tables; an up-to-date one is left alone), then the API.
CMD ["sh", "-c", "slipevo db upgrade && exec slipevo serve --host 0.0.0.0"]
