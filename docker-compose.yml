# slipevo on PostgreSQL and a Ray cluster (README, "Deploy"):
#   docker compose up --build -d --scale ray-worker=2
# The secrets have no defaults: set them in `.env` next to this file (or in the environment).
#   SLIPEVO_API_TOKEN  bearer token of every API request but /healthz
#   POSTGRES_PASSWORD  the database's password
#   RAY_AUTH_TOKEN     the token that every Ray node and driver of the cluster shares
# The API is published on port 8000; Ray's ports (GCS, dashboard, client) stay inside the
# project's network. The profile `metrics` adds Prometheus (its UI on the host's 127.0.0.1:9090). Valid for Compose v2 (`docker compose`) and v1 (`docker-compose` >= 1.27).

# slipevo's image: built once (by ray-head), run by ray-head, ray-worker, api and jobworker.
x-slipevo: &slipevo
  image: slipevo:latest
  pull_policy: never
  restart: unless-stopped

x-ray: &ray
  RAY_AUTH_TOKEN: ${RAY_AUTH_TOKEN:?set RAY_AUTH_TOKEN in .env (README, Deploy)}
  RAY_USAGE_STATS_ENABLED: "0"

x-database: &database
  # libpq takes the password from PGPASSWORD: any characters, no URL-quoting.
  SLIPEVO_DATABASE_URL: postgresql+psycopg://slipevo@postgres:5432/slipevo
  PGPASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env (README, Deploy)}
  # The API's and the job worker's log lines: plain, or json for a log collector (README, Logs).
  SLIPEVO_LOG_FORMAT: ${SLIPEVO_LOG_FORMAT:-plain}

services:
  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: slipevo
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env (README, Deploy)}
      POSTGRES_DB: slipevo
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U slipevo -d slipevo"]
      interval: 5s
      timeout: 5s
      retries: 12

  ray-head:
    <<: *slipevo
    build:
      context: .
      args:
        BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim}  # any Debian-based image with python3 >= 3.11
    command: >-
      ray start --head --block --port=6379 --dashboard-host=0.0.0.0 --num-cpus=0
    environment:
      <<: *ray
    shm_size: 2gb
    healthcheck:
      test: ["CMD", "ray", "status", "--address=ray-head:6379"]
      interval: 10s
      timeout: 10s
      retries: 12
      start_period: 20s

  ray-worker:
    <<: *slipevo
    command: ray start --address=ray-head:6379 --block
    environment:
      <<: *ray
    shm_size: 2gb
    depends_on:
      ray-head:
        condition: service_healthy

  api:
    <<: *slipevo
    # The schema first (the job worker starts once the API is healthy, so after the upgrade).
    command: sh -c "slipevo db upgrade && exec slipevo serve --no-worker --host 0.0.0.0 --port 8000"
    environment:
      <<: *database
      SLIPEVO_API_TOKEN: ${SLIPEVO_API_TOKEN:?set SLIPEVO_API_TOKEN in .env (README, Deploy)}
    ports:
      - "8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8000/healthz"]
      interval: 10s
      timeout: 5s
      retries: 6
      start_period: 10s

  jobworker:
    <<: *slipevo
    # A Ray driver needs a local Ray node: join the cluster without CPUs, then run the worker.
    command: >-
      sh -c "ray start --address=ray-head:6379 --num-cpus=0
      && exec slipevo worker --workers ray"
    shm_size: 2gb
    environment:
      <<: [*database, *ray]
      RAY_ADDRESS: ray-head:6379
      SLIPEVO_LEASE_SECONDS: "60"
    depends_on:
      postgres:
        condition: service_healthy
      ray-head:
        condition: service_healthy
      api:
        condition: service_healthy

  # Optional: `docker compose --profile metrics up -d` adds Prometheus (README, "Operations"),
  # scraping the API's /metrics with the API token (deploy/prometheus.yml); its web UI is
  # published on the Docker host's loopback only (it has no login of its own).
  prometheus:
    image: prom/prometheus:v3.5.0
    profiles: [metrics]
    restart: unless-stopped
    # Prometheus reads a bearer token from a file: written from the environment into a tmpfs
    # (memory only, never a layer or a volume), readable by Prometheus's user alone.
    entrypoint:
      - sh
      - -c
      - >-
        umask 077 && printf %s "$$SLIPEVO_API_TOKEN" > /run/slipevo/api-token
        && exec /bin/prometheus --config.file=/etc/prometheus/prometheus.yml
        --storage.tsdb.path=/prometheus
    environment:
      SLIPEVO_API_TOKEN: ${SLIPEVO_API_TOKEN:?set SLIPEVO_API_TOKEN in .env (README, Deploy)}
    tmpfs:
      - /run/slipevo
    volumes:
      - ./deploy/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - prometheus:/prometheus
    ports:
      - "127.0.0.1:9090:9090"
    depends_on:
      api:
        condition: service_healthy

volumes:
  pgdata:
  prometheus:
