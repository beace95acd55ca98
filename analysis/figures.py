"""Figures as files: matplotlib on its headless backend."""

from __future__ import annotations


def headless_pyplot():
    """``matplotlib.pyplot`` on the Agg backend: plots are files, and this works with no display."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
