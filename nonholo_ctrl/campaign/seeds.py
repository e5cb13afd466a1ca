"""Deterministic seeds: every random draw of a campaign is a function of (campaign seed, purpose, cell, chunk)."""

from __future__ import annotations

import numpy as np

_STARTS, _TASK = 0, 1


def task_seed(campaign_seed: int, cell: int, chunk: int) -> int:
    """The noise seed of task (cell, chunk): independent of how many workers run the campaign or in which order.

    Parameters
    ----------
    campaign_seed : int
        The campaign's seed.
    cell, chunk : int
        The task's cell and chunk.

    Returns
    -------
    int
        A 64-bit seed drawn from ``SeedSequence(campaign_seed, spawn_key=(1, cell, chunk))``.
    """
    seq = np.random.SeedSequence(campaign_seed, spawn_key=(_TASK, cell, chunk))
    return int(seq.generate_state(1, np.uint64)[0])


def starts_rng(campaign_seed: int) -> np.random.Generator:
    """The generator the campaign's starts are drawn from.

    Parameters
    ----------
    campaign_seed : int
        The campaign's seed.

    Returns
    -------
    numpy.random.Generator
        Seeded from ``SeedSequence(campaign_seed, spawn_key=(0,))``.
    """
    return np.random.default_rng(np.random.SeedSequence(campaign_seed, spawn_key=(_STARTS,)))
