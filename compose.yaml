# cubeprobe scaled out (README, "Scale-out"): Redis, two API replicas, render workers.
#   docker compose up --build --scale worker=2
# The API replicas listen on 8001 and 8002; put a load balancer in front of them, routing
# /batches/{id}... to the replica that accepted the batch (or run a single batch replica).
x-cubeprobe: &cubeprobe
  build:
    context: .
    args:
      CUBEPROBE_EXTRAS: "[scale]"
  image: cubeprobe:scale
  environment: &env
    CUBEPROBE_BROKER_URL: redis://redis:6379/0
    CUBEPROBE_SHARED_CACHE_URL: redis://redis:6379/1
    CUBEPROBE_SHARED_CACHE_BYTES: "2147483648"
    CUBEPROBE_RENDER_DEADLINE_S: "60"
  depends_on:
    redis:
      condition: service_healthy

services:
  redis:
    image: redis:7-bookworm
    # The shared tier keeps its own byte budget; Redis itself must never evict the queues.
    # The append-only file (fsync'd every second, no RDB snapshots) keeps queued tasks,
    # delivery counts and the tier's bookkeeping across a restart; Redis rewrites it when it
    # doubles, so it stays about the size of the data. It lives in the image's working
    # directory /data (Redis's default `dir`), a named volume.
    command: ["redis-server", "--save", "", "--appendonly", "yes", "--appendfsync", "everysec",
              "--maxmemory-policy", "noeviction"]
    volumes: ["redis-data:/data"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 2s
      timeout: 2s
      retries: 15

  api-a: &api
    <<: *cubeprobe
    environment:
      <<: *env
      CUBEPROBE_WORKERS: "0"  # no local pool: every render goes to the workers
    ports: ["8001:8000"]
    volumes: ["api-a-data:/var/lib/cubeprobe/data"]

  api-b:
    <<: *api
    ports: ["8002:8000"]
    volumes: ["api-b-data:/var/lib/cubeprobe/data"]

  worker:
    <<: *cubeprobe
    command: ["cubeprobe", "worker", "--concurrency", "4"]
    healthcheck:
      disable: true
    # On a GPU host: `deploy: {resources: {reservations: {devices: [{driver: nvidia,
    # device_ids: ["0"], capabilities: [gpu, graphics]}]}}}` and one service per GPU.

volumes:
  redis-data:
  api-a-data:
  api-b-data:
