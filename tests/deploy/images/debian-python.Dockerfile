# A stand-in for the official Python image where no image registry is reachable: Python from
# Debian's packages on a minimal Debian (DEBIAN: `debootstrap --variant=minbase`, `docker import`).
# build-host-ca.crt is the trust store of the machine that builds it, so that pip and apt work
# behind that machine's TLS proxy as they do on the machine itself.
ARG DEBIAN
FROM ${DEBIAN}
COPY build-host-ca.crt /usr/local/share/ca-certificates/build-host.crt
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        ca-certificates python3 python3-venv \
    && rm -rf /var/lib/apt/lists/*
ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt \
    LANG=C.UTF-8
CMD ["python3"]
