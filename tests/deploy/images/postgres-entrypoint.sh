#!/bin/sh
# What docker-compose.yml needs of the official postgres image's entrypoint: an empty PGDATA
# gets the superuser POSTGRES_USER with the password POSTGRES_PASSWORD and the database
# POSTGRES_DB; connections over TCP must give that password (scram-sha-256).
set -eu
if [ ! -s "$PGDATA/PG_VERSION" ]; then
    password=$(mktemp)
    printf '%s\n' "$POSTGRES_PASSWORD" > "$password"
    initdb --username="$POSTGRES_USER" --pwfile="$password" --encoding=UTF8 --locale=C.UTF-8 \
        --auth-local=trust --auth-host=scram-sha-256 >/dev/null
    rm "$password"
    echo "host all all all scram-sha-256" >> "$PGDATA/pg_hba.conf"
    echo "CREATE DATABASE \"$POSTGRES_DB\" OWNER \"$POSTGRES_USER\";" |
        postgres --single -D "$PGDATA" postgres >/dev/null
fi
exec "$@"
