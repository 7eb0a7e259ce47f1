"""Measured headings (Argoverse 2) travel into the sample relative to its frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from home_lab.data.sample import build_sample
from home_lab.data.sources.argoverse2 import load_scenario

AV2 = Path(__file__).parents[1] / "fixtures" / "av2_sample" / "0a1e6f0a-1817-4a98-b02e-db8c9327d151"


def test_history_headings_relative_to_frame_and_rotated() -> None:
    scene = load_scenario(AV2)
    s = build_sample(scene)
    rel = s.extra["history_heading"]
    assert rel.shape == s.history_valid.shape
    assert abs(rel[0, -1]) < 1e-6  # the frame's +x is the target's measured heading
    # an independent check: city heading = frame heading + relative heading (mod 2 pi)
    rows = [scene.track_ids.index(t) for t in s.track_ids if t] or [scene.target_index]
    city = scene.headings[rows[0], : scene.num_history]
    err = np.angle(np.exp(1j * (city - (s.heading + rel[0]))))
    assert np.abs(err[s.history_valid[0]]).max() < 1e-5
    r = s.rotated(0.4)
    turned = np.angle(np.exp(1j * (r.extra["history_heading"] - rel - 0.4)))
    assert np.abs(turned[s.history_valid]).max() < 1e-5
