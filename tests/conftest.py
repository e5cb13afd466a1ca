"""Shared fixtures: headless plotting."""

import matplotlib

matplotlib.use("Agg")
