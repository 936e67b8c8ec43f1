"""Closed-form and semi-analytic models of wrist bioimpedance (no meshes).

``LayeredWrist`` holds the parameters (SI units); ``tetrapolar_impedance`` and
``surface_potential`` evaluate the paper's three-layer model with a buried artery
(Supplementary Discussion 5.1-5.2); ``ArterySeries`` is the fast path for heartbeat time
series; ``closed_form`` and ``reference`` are the independent checks.  ``artery`` is the
corrected artery term (issue 9, validated against the FEM): ``artery_effect``,
``CorrectedArterySeries``, ``tetrapolar_impedance(p, model="corrected")``.
"""
from .layered import surface_potential, tetrapolar_impedance
from .parameters import TABLE1_RANGES, LayeredWrist
from .timeseries import ArterySeries, tetrapolar_impedance_series
from .artery import CorrectedArterySeries, artery_effect

__all__ = ["ArterySeries", "CorrectedArterySeries", "LayeredWrist", "artery_effect", "TABLE1_RANGES", "surface_potential",
           "tetrapolar_impedance", "tetrapolar_impedance_series"]
