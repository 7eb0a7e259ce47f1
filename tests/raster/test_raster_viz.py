"""The raster picture: colour composite semantics and the ``python -m home_lab.viz`` CLI."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from home_lab.raster.channels import ChannelLayout, heading_to_rgb
from home_lab.reporting.raster_picture import composite, load_sample
from home_lab.viz import CONF_DIR, main

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


@pytest.fixture
def viz(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Callable[..., None]:
    """``python -m home_lab.viz ARGS`` in-process, in a scratch working directory."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)

    def run(*args: str) -> None:
        monkeypatch.setattr(sys, "argv", ["home_lab.viz", *args])
        main()

    return run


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


def test_cli_writes_png(viz: Callable[..., None], tmp_path: Path) -> None:
    viz("raster=cpu", "seed=3", "out=x/raster.png")
    picture = mpimg.imread(tmp_path / "x" / "raster.png")
    assert picture.shape[:2] == (820, 1800)
    assert picture[..., :3].std() > 0.05  # not blank
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]  # no Hydra output folders


def test_cli_raster_overrides_and_yaml(viz: Callable[..., None], tmp_path: Path) -> None:
    """A raster field on the command line, or a raster yaml of one's own."""
    viz("raster=cpu", "raster.num_history=4", "raster.history_stride=1", "out=a.png")
    assert mpimg.imread(tmp_path / "a.png").shape[:2] == (820, 1800)
    own = tmp_path / "mine.yaml"
    own.write_text((CONF_DIR / "cpu.yaml").read_text())
    viz(f"raster_yaml={own}", "out=b.png")
    assert (tmp_path / "b.png").stat().st_size > 1000


def test_cli_help(viz: Callable[..., None], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        viz("--help")
    text = capsys.readouterr().out
    for option in ("what=", "source=", "path=", "map_dir=", "raster=", "raster_yaml=", "seed=",
                   "out="):  # fmt: skip
        assert option in text, option


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["source=av2"], "path (the scenario folder or sequence CSV) is required for av2"),
        (["source=av1", f"path={FIXTURES}/av1/val/data/1.csv"], "map_dir"),
        (["source=kitti"], "full_key: source"),
        (["what=map"], "full_key: what"),
        (["seed=abc"], "full_key: seed"),
        (["raster_yaml=nope.yaml"], "raster config not found: nope.yaml"),
        (["raster=nope"], "Could not find 'raster/nope'"),
        (["colour=red"], "Key 'colour' is not in struct"),
        (["+colour=red"], "Key 'colour' not in 'VizOptions'"),
    ],
    ids=[
        "av2-no-path",
        "av1-no-map",
        "source",
        "what",
        "seed",
        "raster_yaml",
        "raster",
        "unknown",
        "unknown-added",
    ],  # fmt: skip
)
def test_cli_errors_name_the_key(
    viz: Callable[..., None], args: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        viz(*args, "out=never.png")
    assert exit_info.value.code == 1
    assert expected in capsys.readouterr().err


def test_load_sample_of_every_source() -> None:
    av1 = FIXTURES / "av1"
    if not (av1 / "val" / "data" / "1.csv").is_file():
        pytest.skip(f"the Argoverse 1 fixture is missing: {av1}")
    one = load_sample("av1", av1 / "val" / "data" / "1.csv", av1 / "map_files", 0)
    assert one.num_agents >= 1 and one.map.num_lanes > 0
    assert load_sample("synthetic", None, None, 1).num_agents > 1
    with pytest.raises(ValueError, match="source must be one of"):
        load_sample("kitti", None, None, 0)
