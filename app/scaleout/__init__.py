"""Scale-out: remote Celery workers, the shared Redis tier and cross-replica single flight.

Nothing here is imported unless CUBEPROBE_BROKER_URL or CUBEPROBE_SHARED_CACHE_URL is set;
celery and redis come with the `scale` extra (README, "Scale-out").
"""
