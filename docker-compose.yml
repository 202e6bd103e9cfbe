# The bench as containers on the host's CAN network (vcan0 or can0 on the host; Docker cannot
# create CAN interfaces in a container's own network namespace, so every service uses the host's).
#   SCENARIO=scenarios/case2.yaml LAW=feedforward CAN_CHANNEL=vcan0 docker compose up
# The logger records the whole bus (wall-clock timestamps) into ./out/bus-<channel>.blf;
# `hil score out/bus-vcan0.blf` scores it.

x-node: &node
  build: .
  image: maxxforce-hil:latest
  network_mode: host
  environment:
    CAN_INTERFACE: ${CAN_INTERFACE:-socketcan}
    CAN_CHANNEL: ${CAN_CHANNEL:-vcan0}
  volumes:
    - ./out:/work/out
    - ./scenarios:/work/scenarios:ro

services:
  logger:
    <<: *node
    command: ["python", "-m", "can.logger", "-i", "${CAN_INTERFACE:-socketcan}", "-c", "${CAN_CHANNEL:-vcan0}",
              "-f", "/work/out/bus-${CAN_CHANNEL:-vcan0}.blf"]
  controller:
    <<: *node
    depends_on: [logger]
    command: ["maxxforce-controller", "--law", "${LAW:-adaptive}", "--summary", "/work/out/controller.json",
              "-i", "${CAN_INTERFACE:-socketcan}", "-c", "${CAN_CHANNEL:-vcan0}"]
  emulator:
    <<: *node
    depends_on: [controller]
    command: ["maxxforce-emulator", "--scenario", "/work/${SCENARIO:-scenarios/case1.yaml}", "--mode", "realtime",
              "--summary", "/work/out/emulator.json", "-i", "${CAN_INTERFACE:-socketcan}",
              "-c", "${CAN_CHANNEL:-vcan0}"]
