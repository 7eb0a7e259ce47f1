"""The raster picture: colour composite semantics and the ``python -m home_lab.viz`` CLI."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from home_lab.raster.channels import ChannelLayout, heading_to_rgb
from home_lab.viz import composite, main


def test_composite_colours() -> None:
    layout = ChannelLayout(num_history=3)
    image = np.zeros((layout.num_channels, 8, 8), np.uint8)
    image[0] = 255  # all drivable
    image[2:5, 1, 1] = heading_to_rgb(np.array(np.pi / 2))  # a +y lane pixel
    image[layout.target_channel(2), 2, 2] = 255  # the target now
    image[layout.target_channel(0), 3, 3] = 255  # the target, oldest step
    image[layout.others_channel(2), 4, 4] = 255  # a neighbour now
    rgb = composite(image, layout)
    np.testing.assert_allclose(rgb[0, 0], [0.22] * 3)  # plain drivable: dark grey
    lane = rgb[1, 1]
    np.testing.assert_allclose(lane / lane.max(), [0.5, 1.0, 0.0], atol=0.02)  # hue kept
    np.testing.assert_allclose(rgb[2, 2], [1.0, 1.0, 1.0])  # target: white
    assert rgb[3, 3].max() < 0.5 and np.allclose(rgb[3, 3], rgb[3, 3][0])  # older: fainter
    assert rgb[4, 4][2] > rgb[4, 4][0] + 0.5  # others: blue
    with pytest.raises(ValueError, match="C=11"):
        composite(image[:5], layout)


def test_cli_writes_png(tmp_path: Path) -> None:
    out = main(["raster", "--preset", "cpu", "--out", str(tmp_path / "x" / "raster.png")])
    picture = mpimg.imread(out)
    assert picture.shape[:2] == (820, 1800)
    assert picture[..., :3].std() > 0.05  # not blank


def test_cli_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--path"):
        main(["raster", "--source", "av2", "--out", str(tmp_path / "a.png")])
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        main(["raster", "--config", str(tmp_path / "nope.yaml")])


def test_cli_reads_argoverse1(tmp_path: Path) -> None:
    pytest.importorskip("home_lab.data.argoverse1", reason="the Argoverse 1 reader")
    fixture = Path(__file__).resolve().parents[1] / "fixtures" / "av1"
    if not (fixture / "val" / "data" / "1.csv").is_file():
        pytest.skip(f"the Argoverse 1 fixture is missing: {fixture}")
    args = ["raster", "--source", "av1", "--path", str(fixture / "val" / "data" / "1.csv")]
    args += ["--map-dir", str(fixture / "map_files"), "--out", str(tmp_path / "av1.png")]
    assert mpimg.imread(main(args)).shape[:2] == (820, 1800)
