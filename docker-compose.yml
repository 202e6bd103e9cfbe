# The bench as containers on the host's network: python-can's logger, the controller and the emulator
# (realtime) on one CAN bus that the host provides. Every service uses the host's network (the embedded
# hub on 127.0.0.1, or vcan0/can0: Docker cannot create CAN interfaces in a container's own network
# namespace), and no network of its own is created. See the README's "Docker compose" section:
#   .venv/bin/can-hub &                        # the embedded hub on 127.0.0.1:29536 (or vcan0, below)
#   SCENARIO=scenarios/case2.yaml docker compose up --exit-code-from emulator
#   .venv/bin/hil score out/compose/bus.blf --scenario case2 --law adaptive
# Knobs (environment): SCENARIO (scenarios/case1.yaml), LAW (adaptive), HIL_OUT (./out/compose),
# HIL_HUB_PORT (29536); for vcan0: CAN_INTERFACE=socketcan CAN_CHANNEL=vcan0.
# Image: HIL_BASE_IMAGE (python:3.11-slim) and HIL_WHEELS (empty: from the package index), see the Dockerfile.

x-node: &node
  image: maxxforce-hil:latest
  network_mode: host
  environment:
    CAN_INTERFACE: ${CAN_INTERFACE:-socketcand}
    CAN_CHANNEL: ${CAN_CHANNEL:-hil0}
    CAN_CONFIG: '{"host": "127.0.0.1", "port": ${HIL_HUB_PORT:-29536}}'   # socketcand only
  volumes:
    - ${HIL_OUT:-./out/compose}:/work/out
  # ready = the process holds its bus socket (socketcand or SocketCAN alike)
  healthcheck: &bus-open
    test: ["CMD-SHELL", "ls -l /proc/1/fd | grep -q socket:"]
    interval: 1s
    timeout: 5s
    retries: 60

services:
  logger:
    <<: *node
    build:
      context: .
      args:
        BASE: ${HIL_BASE_IMAGE:-python:3.11-slim}
        WHEELS: ${HIL_WHEELS:-}
    stop_signal: SIGINT   # can.logger flushes and closes its file on Ctrl-C
    command: ["python", "-m", "can.logger", "-f", "/work/out/bus.blf"]
  controller:
    <<: *node
    depends_on:
      logger: {condition: service_healthy}
    command: ["maxxforce-controller", "--law", "${LAW:-adaptive}", "--summary", "/work/out/controller.json",
              "--log", "/work/out/controller.blf"]
  emulator:
    <<: *node
    depends_on:
      controller: {condition: service_healthy}
    healthcheck: {disable: true}
    command: ["maxxforce-emulator", "--scenario", "/work/${SCENARIO:-scenarios/case1.yaml}", "--mode", "realtime",
              "--summary", "/work/out/emulator.json", "--log", "/work/out/emulator.blf"]

networks:
  default:          # every service is on the host's network: nothing to create
    name: host
    external: true
