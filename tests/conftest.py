"""Shared fixtures: seeded random parameter sets spanning Supplementary Table 1."""
import numpy as np
import pytest

from analytic import TABLE1_RANGES, LayeredWrist


def table1_sample(rng: np.random.Generator, n: int) -> LayeredWrist:
    """n random models over Table 1's ranges (skin conductivity log-uniform), artery in the
    muscle: its top lies below the fat, within the table's 3-7.5 mm depth range."""
    u = lambda name: rng.uniform(TABLE1_RANGES[name][1], TABLE1_RANGES[name][2], n)
    lo, hi = TABLE1_RANGES["sigma_skin"][1:]
    skin, fat, radius = u("skin_thickness"), u("fat_thickness"), u("artery_radius")
    top_lo = np.maximum(TABLE1_RANGES["artery_top_depth"][1], skin + fat)
    top = rng.uniform(top_lo, TABLE1_RANGES["artery_top_depth"][2])
    return LayeredWrist(sigma_skin=np.exp(rng.uniform(np.log(lo), np.log(hi), n)),
                        sigma_fat=u("sigma_fat"), sigma_muscle=u("sigma_muscle"),
                        sigma_blood=u("sigma_blood"), skin_thickness=skin, fat_thickness=fat,
                        artery_radius=radius, artery_depth=top + radius,
                        artery_offset=u("artery_offset"))


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
