# The image of docker-compose.yml: the emulator, the controller, the bench (`hil`) and python-can's logger.
#
#   docker compose build          # FROM python:3.11-slim; the project and its dependencies from PyPI
#
# Without an image registry or network (.ci/docker/build-image does this): any base with python3 and its
# venv module, and the project installed from wheels in the build context with no package index at all:
#   docker build --network none --build-arg BASE=maxxforce-hil-base:bookworm --build-arg WHEELS=build/wheels \
#       -t maxxforce-hil:latest .
# WHEELS names a directory of the build context: the project's wheel in it, every dependency's wheel in
# its deps/ (`pip wheel . --wheel-dir build/wheels/deps`, then the project's wheel moved up one level).
ARG BASE=python:3.11-slim
FROM ${BASE}
ARG WHEELS=
ENV PATH=/opt/hil/bin:$PATH PYTHONUNBUFFERED=1 PIP_DISABLE_PIP_VERSION_CHECK=1 MPLBACKEND=Agg
RUN python3 -m venv /opt/hil
# the dependencies first: a layer that changes only with them (nothing copied here without WHEELS)
COPY .dockerignore ${WHEELS:-.dockerignore}/deps* /tmp/deps/
RUN if [ -n "$WHEELS" ]; then pip install --no-cache-dir --no-index --no-deps /tmp/deps/*.whl; fi \
    && rm -rf /tmp/deps
COPY . /src
RUN if [ -n "$WHEELS" ]; then \
        pip install --no-cache-dir --no-index --find-links "/src/$WHEELS/deps" "/src/$WHEELS"/maxxforce_hil-*.whl; \
    else \
        pip install --no-cache-dir /src; \
    fi && rm -rf /src
WORKDIR /work
COPY scenarios ./scenarios
CMD ["hil", "--help"]
