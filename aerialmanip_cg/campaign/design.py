"""The random numbers of a campaign, reproducible by run index.

Run i draws its initial state from numpy.random.SeedSequence(seed, spawn_key=(i, 0)), and with
[sensing] its noise from the seed that SeedSequence(seed, spawn_key=(i, 2)) generates. Its
dispersed values are ppf(u) of a point u of the unit cube: with sampling = "random", u comes
from SeedSequence(seed, spawn_key=(i, 1)); with "sobol", u is point i of one scrambled Sobol'
sequence; with "lhs", row i of one Latin hypercube of all the runs. Either way a run's numbers
depend on the seed and its index only, never on workers, chunks or backends.
"""

import warnings
from functools import lru_cache

import numpy as np
from scipy.stats import qmc

from aerialmanip_cg.campaign.spec import Campaign
from aerialmanip_cg.uncertainty import DESIGN_STREAM, run_rng, values_at

# The key of the one generator that scrambles the Sobol' sequence or builds the hypercube.
_DESIGN_KEY = (2**32 - 1,)


def _design_rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=_DESIGN_KEY))


@lru_cache(maxsize=4)
def _latin_hypercube(seed: int, runs: int, d: int) -> np.ndarray:
    design = qmc.LatinHypercube(d, seed=_design_rng(seed)).random(runs)
    design.flags.writeable = False
    return design


def unit_design(campaign: Campaign, start: int, stop: int) -> np.ndarray:
    """Points of the unit cube for runs start..stop-1, one column per dispersion."""
    d = len(campaign.dispersions)
    if d == 0:
        return np.empty((stop - start, 0))
    if campaign.sampling == "random":
        return np.array([run_rng(campaign.seed, i, DESIGN_STREAM).random(d) for i in range(start, stop)])
    if campaign.sampling == "sobol":
        sampler = qmc.Sobol(d, scramble=True, seed=_design_rng(campaign.seed))
        if start > 0:  # fast_forward(0) overflows in SciPy's Sobol'
            sampler.fast_forward(start)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # balance wants powers of 2; the index decides
            return sampler.random(stop - start)
    return _latin_hypercube(campaign.seed, campaign.runs, d)[start:stop].copy()


def values_of(campaign: Campaign, unit: np.ndarray) -> list[dict[str, float]]:
    """The dispersed values of runs from their points of the unit cube (one row each); the
    inverse CDFs are evaluated a column at a time."""
    return values_at(campaign.dispersions, unit)
