# slipevo: the API, the job worker and the Ray nodes all run this image (docker-compose.yml).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# curl: the health checks of docker-compose.yml
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
# The project as pyproject.toml describes it (its packages and the `slipevo` console script).
COPY pyproject.toml README.md ./
COPY sim ./sim
COPY worker ./worker
COPY service ./service
COPY clients ./clients
RUN pip install .

RUN useradd --create-home slipevo && mkdir -p /data && chown slipevo /data
USER slipevo
ENV SLIPEVO_DATA_DIR=/data
EXPOSE 8000
CMD ["slipevo", "serve", "--host", "0.0.0.0"]
