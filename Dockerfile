# axleload web service: one uvicorn worker on the embedded defaults (SQLite, local process pool).
#   docker build -t axleload .
#   docker run --hostname axleload -p 8000:8000 -v axleload-data:/data axleload
# Served under another name than localhost, or reachable by others: name the host and set a token,
#   docker run --hostname axleload -p 8000:8000 -v axleload-data:/data \
#              -e AXLELOAD_ALLOWED_HOSTS=bridges.example.org \
#              -e AXLELOAD_API_TOKEN=... axleload
# BASE_IMAGE: any image with Python 3.11 as `python` and `pip` on the PATH and `useradd` will do
# (without a registry, one made from Debian packages: docs/deploy.md). Build with `--format docker`
# under podman or buildah, or the HEALTHCHECK is dropped (the OCI format has none).
ARG BASE_IMAGE=python:3.11-slim

# Stage 1: the wheel, built from the sources, and the list of its dependencies.
FROM ${BASE_IMAGE} AS wheel
WORKDIR /src
COPY pyproject.toml ./
RUN python -c "import tomllib; p = tomllib.load(open('pyproject.toml', 'rb'))['project']; \
print('\n'.join(p['dependencies'] + p['optional-dependencies']['postgres']))" > requirements.txt
COPY setup.py README.md ./
COPY core ./core
COPY app ./app
COPY static ./static
RUN pip wheel --no-deps --wheel-dir /dist .

# Stage 2: the service. The dependencies first (a layer that survives code changes), then the wheel.
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_ROOT_USER_ACTION=ignore \
    OMP_NUM_THREADS=1 \
    OPENBLAS_NUM_THREADS=1 \
    MKL_NUM_THREADS=1 \
    NUMBA_CACHE_DIR=/opt/axleload/numba-cache \
    AXLELOAD_DATA_DIR=/data

WORKDIR /opt/axleload
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin axleload

COPY --from=wheel /src/requirements.txt /tmp/requirements.txt
# No byte code at install (--no-compile) and no test suites of the scientific stack: about 190 MB less.
RUN pip install --no-compile -r /tmp/requirements.txt && rm /tmp/requirements.txt \
    && cd "$(python -c 'import sysconfig; print(sysconfig.get_path("purelib"))')" \
    && find numpy scipy numba llvmlite dask distributed plotly -depth -type d -name tests -exec rm -rf {} +
COPY --from=wheel /dist/ /tmp/dist/
# The wheel carries the dashboard and the migrations. Then the service's modules are imported and the
# engine's kernels compiled once (numba's cache), which writes the byte code of what the service and
# its workers run, and of nothing else.
RUN pip install --no-deps --no-compile /tmp/dist/*.whl && rm -rf /tmp/dist \
    && mkdir -p "$NUMBA_CACHE_DIR" /data \
    && PYTHONDONTWRITEBYTECODE= python -c "import app.cli, app.main, core; core.warm_up()" \
    && chown -R axleload:axleload /data "$NUMBA_CACHE_DIR"

USER axleload
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD python -c "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status == 200 else 1)"
CMD ["axleload", "serve", "--host", "0.0.0.0", "--port", "8000"]
