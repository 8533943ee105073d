"""Shared test configuration: headless plotting, hypothesis profile."""

import os

import matplotlib
from hypothesis import HealthCheck, settings

matplotlib.use("Agg")
os.environ.setdefault("JUPYTER_PREFER_ENV_PATH", "1")

settings.register_profile(
    "study",
    max_examples=40,
    deadline=None,
    derandomize=True,  # the same examples on every run: CI and the book stay reproducible
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("study")
