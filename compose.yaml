# axleload beyond one machine: the service, PostgreSQL as its job store, a Dask scheduler and two
# workers (docs/deploy.md, "PostgreSQL and a Dask cluster"). Every service runs the project's image
# (build it first: `docker build -t axleload .`); the scheduler's and the workers' commands are those
# tests/app/test_chunked_distributed.py starts (there on 127.0.0.1 with a free port).
#
#   docker compose up -d          # then http://localhost:8000
#   docker compose up -d --scale worker=4
#
# Change the passwords and the token; the workers need neither the database nor the data volume.
services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: axleload
      POSTGRES_PASSWORD: change-me
      POSTGRES_DB: axleload
    volumes: [db-data:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "axleload", "-d", "axleload"]
      interval: 5s
      retries: 10
  scheduler:
    image: axleload
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    healthcheck: {disable: true}   # the image's asks the service's /api/health
  worker:
    image: axleload
    command: ["dask", "worker", "tcp://scheduler:8786", "--nworkers", "1", "--nthreads", "1", "--no-dashboard"]
    healthcheck: {disable: true}
    deploy:
      replicas: 2
    depends_on: [scheduler]
  axleload:
    image: axleload
    hostname: axleload           # jobs left running by a replaced container are recognised as its own
    ports: ["8000:8000"]
    volumes: [axleload-data:/data]
    environment:
      AXLELOAD_DATABASE_URL: postgresql+psycopg://axleload:change-me@db/axleload
      AXLELOAD_DASK_ADDRESS: tcp://scheduler:8786
      AXLELOAD_ALLOWED_HOSTS: localhost,127.0.0.1
      AXLELOAD_API_TOKEN: change-me-too
    depends_on:
      db: {condition: service_healthy}
      scheduler: {condition: service_started}
volumes:
  db-data:
  axleload-data:
