# Test-only override of docker-compose.yml for a machine without an image registry whose test
# traffic must stay on loopback. Every service joins one network namespace of its own (that of
# the `netns` service, which has no interface but lo): no container network, no bridge, nothing
# listening on any of the machine's addresses, and every service reaches the others on
# 127.0.0.1 (hosts: the service names). The machine's own ports are not in that namespace, so
# the services keep docker-compose.yml's ports; the Ray nodes, sharing one address, take free
# ports for their dashboard agents. Images are built on the host's network; PostgreSQL comes
# from Debian's packages on a local Debian image (TEST_DEBIAN_IMAGE). Host networking would not
# do: Ray nodes of a multi-node cluster listen on every address of the machine.
# Commands differ from docker-compose.yml only in address and port options (test_compose.py).

x-slipevo: &slipevo
  image: ${TEST_IMAGE:?the slipevo image to build}
  network_mode: service:netns
  volumes:
    - ./tests/deploy/hosts:/etc/hosts:ro

services:
  netns:
    image: ${TEST_DEBIAN_IMAGE:?a local Debian image}
    command: ["sh", "-c", "trap 'exit 0' TERM; sleep infinity & wait"]
    network_mode: none

  postgres:
    image: ${TEST_IMAGE}-postgres
    build:
      context: tests/deploy/images
      dockerfile: postgres.Dockerfile
      network: host
      args:
        DEBIAN: ${TEST_DEBIAN_IMAGE}
    network_mode: service:netns

  ray-head:
    <<: *slipevo
    build:
      network: host

  ray-worker:
    <<: *slipevo
    command: ray start --address=ray-head:6379 --block --dashboard-agent-listen-port=0
    cpus: 1  # two workers on a 2-core machine: one CPU each

  api:
    <<: *slipevo
    ports: !reset []  # nothing to publish from a namespace of its own (Compose v2)

  jobworker:
    <<: *slipevo
    command: >-
      sh -c "ray start --address=ray-head:6379 --num-cpus=0 --dashboard-agent-listen-port=0
      && exec slipevo worker --workers ray"
    environment:
      SLIPEVO_LEASE_SECONDS: "10"
      SLIPEVO_HEARTBEAT_SECONDS: "1"
      SLIPEVO_POLL_SECONDS: "0.5"

  prometheus:  # (profile metrics: not started by the tests; its image is not built here)
    network_mode: service:netns
    volumes:
      - ./tests/deploy/hosts:/etc/hosts:ro
    ports: !reset []
