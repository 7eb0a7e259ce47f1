"""Endpoint samplers: heatmap (B, H, W) -> K endpoints (B, K, 2) in metres."""

from home_lab.samplers.functional import (
    EndpointProbabilities,
    endpoint_probabilities,
    fde_sample,
    fde_trace,
    kmeans_sample,
    mr_sample,
    mr_sample_literal,
    nms_sample,
)
from home_lab.samplers.samplers import (
    AllSamplers,
    FDESampler,
    KMeansSampler,
    MRSampler,
    NMSSampler,
    Sampler,
    SampleSets,
)

__all__ = [
    "AllSamplers",
    "EndpointProbabilities",
    "FDESampler",
    "KMeansSampler",
    "MRSampler",
    "NMSSampler",
    "SampleSets",
    "Sampler",
    "endpoint_probabilities",
    "fde_sample",
    "fde_trace",
    "kmeans_sample",
    "mr_sample",
    "mr_sample_literal",
    "nms_sample",
]
