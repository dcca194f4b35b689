# slipevo on PostgreSQL and a Ray cluster:
#   docker compose up --build --scale ray-worker=4
# The API is on http://localhost:8000 (OpenAPI at /docs); `slipevo submit --url ...` talks to it.
name: slipevo

x-slipevo: &slipevo
  build:
    context: .
    dockerfile: Dockerfile
  image: slipevo:latest
  restart: unless-stopped

x-database: &database
  SLIPEVO_DATABASE_URL: postgresql+psycopg://slipevo:slipevo@postgres:5432/slipevo

services:
  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: slipevo
      POSTGRES_PASSWORD: slipevo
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
    command: >-
      ray start --head --block --port=6379 --dashboard-host=0.0.0.0 --num-cpus=0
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
    shm_size: 2gb
    depends_on:
      ray-head:
        condition: service_healthy

  api:
    <<: *slipevo
    command: slipevo serve --no-worker --host 0.0.0.0 --port 8000
    environment:
      <<: *database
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
      <<: *database
      RAY_ADDRESS: ray-head:6379
      SLIPEVO_LEASE_SECONDS: "60"
    depends_on:
      postgres:
        condition: service_healthy
      ray-head:
        condition: service_healthy
      api:
        condition: service_healthy

volumes:
  pgdata:
