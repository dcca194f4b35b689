# Prometheus's configuration for the compose stack's optional `prometheus` service (profile
# `metrics`; README, "Operations" → "Metrics"): it scrapes slipevo's API at /metrics with the
# API token, which the service writes from SLIPEVO_API_TOKEN into a memory-only file at start
# (Prometheus reads a bearer token from its configuration or a file, never from the
# environment). The API caches the database's figures for SLIPEVO_METRICS_CACHE_SECONDS (5 s).
global:
  scrape_interval: 15s
  scrape_timeout: 10s
  evaluation_interval: 15s

scrape_configs:
  - job_name: slipevo
    metrics_path: /metrics
    scheme: http
    authorization:
      type: Bearer
      credentials_file: /run/slipevo/api-token
    static_configs:
      - targets: ["api:8000"]
