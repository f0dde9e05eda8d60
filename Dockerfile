# cubeprobe service: Mesa llvmpipe renders on any CPU; with the NVIDIA container runtime
# (docker run --gpus all) the driver's EGL library is mounted and used instead.
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=graphics,utility

# The same package list `make system-deps` installs.
COPY system-packages.txt /tmp/system-packages.txt
RUN apt-get update \
 && grep -v '^#' /tmp/system-packages.txt | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/system-packages.txt

WORKDIR /opt/cubeprobe
COPY pyproject.toml README.md ./
COPY renderer ./renderer
COPY app ./app
# `--build-arg CUBEPROBE_EXTRAS=[scale]` adds Celery and Redis (compose.yaml does).
ARG CUBEPROBE_EXTRAS=
RUN pip install ".${CUBEPROBE_EXTRAS}"

RUN useradd --system --uid 10001 --home-dir /var/lib/cubeprobe --create-home cubeprobe
USER cubeprobe
WORKDIR /var/lib/cubeprobe

ENV CUBEPROBE_HOST=0.0.0.0 \
    CUBEPROBE_PORT=8000 \
    CUBEPROBE_DATA_DIR=/var/lib/cubeprobe/data
VOLUME ["/var/lib/cubeprobe/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=3s --start-period=30s --retries=3 \
  CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2)"]
CMD ["cubeprobe", "serve"]
