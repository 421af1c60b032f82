"""Shared test set-up: headless matplotlib, CPU JAX, no network needed."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
