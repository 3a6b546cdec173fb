"""The probabilistic placement map: per object class, a Gaussian mixture over map-frame positions.

`fit.fit_placements` learns one mixture per class (two engines: `sklearn_engine`, the reference, and
`torch_engine`, the batched fast one); `probability.PlacementProbability` turns a stored mixture into
the calibrated probability of an observation; `evaluate` scores a map against the sim's ground truth
and `plot` draws it on the floor plan. The KB side: `samples` (detections per class), `facts` (learn
and store the models), `places` (read them back), `locator` (points to map regions), `patrols`,
`lookalikes` (classes the detector confuses) and `misplaced` (the objects of a patrol that are out of
place).
"""
from __future__ import annotations

from reasoner.placement.fit import fit_placements
from reasoner.placement.model import COVARIANCE_TYPES, CandidateScore, PlacementMixture, n_parameters
from reasoner.placement.probability import PlacementProbability
from reasoner.placement.recency import half_life_weights

__all__ = ["COVARIANCE_TYPES", "CandidateScore", "PlacementMixture", "PlacementProbability",
           "fit_placements", "half_life_weights", "n_parameters"]
