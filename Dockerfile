# Image for docker-compose.yml: the emulator, the controller and python-can's logger.
FROM python:3.11-slim
WORKDIR /work
COPY pyproject.toml README.md ./
COPY dbc ./dbc
COPY j1939 ./j1939
COPY transport ./transport
COPY common ./common
COPY engines ./engines
COPY emulator ./emulator
COPY controller ./controller
COPY bench ./bench
COPY scenarios ./scenarios
RUN pip install --no-cache-dir .
CMD ["hil", "--help"]
