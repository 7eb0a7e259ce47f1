"""Submission writers: Argoverse 1 h5 and Argoverse 2 parquet round trips, city frame."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest

from home_lab.evaluation.submission import to_city, write_argoverse1, write_argoverse2
from home_lab.types import rotation_matrix


def forecasts(n: int = 3, k: int = 6, t: int = 30) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    return rng.normal(0, 20, (n, k, t, 2)), rng.uniform(0, 1, (n, k)), rng.uniform(-3, 3, n)


def test_to_city_inverts_the_target_frame() -> None:
    local, _, heading = forecasts()
    origin = np.array([[2000.0, -300.0], [10.0, 5.0], [-7.0, 4000.0]])
    city = to_city(local, origin, heading)
    for i in range(3):  # AgentSample.to_city: local @ R(heading)^T + origin
        ref = local[i] @ rotation_matrix(heading[i]).T + origin[i]
        np.testing.assert_allclose(city[i], ref, atol=1e-9)


def test_argoverse1_h5_round_trip(tmp_path: Path) -> None:
    traj, prob, _ = forecasts()
    ids = ["1000001", "1000002", "25"]
    path = write_argoverse1(tmp_path / "sub.h5", ids, traj, prob)
    assert not (tmp_path / "sub.h5.tmp").exists()
    with h5py.File(path, "r") as f:
        rows = f["argoverse_forecasting"][()]
    assert rows.shape == (3 * 6 * 30, 4)
    for i, sid in enumerate(ids):
        mine = rows[rows[:, 0] == int(sid)]
        assert len(mine) == 6 * 30
        np.testing.assert_allclose(mine[:, 1:3].reshape(6, 30, 2), traj[i])
        p = mine[::30, 3]
        np.testing.assert_allclose(p, prob[i] / prob[i].sum())
        assert p.sum() == pytest.approx(1.0)
        assert np.all(mine[:, 3].reshape(6, 30) == p[:, None])


def test_argoverse1_rejects_non_integer_ids(tmp_path: Path) -> None:
    traj, prob, _ = forecasts(1)
    with pytest.raises(ValueError, match="integers"):
        write_argoverse1(tmp_path / "sub.h5", ["abc"], traj, prob)
    with pytest.raises(ValueError, match=r"\(N, K\)"):
        write_argoverse1(tmp_path / "sub.h5", ["1"], traj, prob[:, :3])


def test_argoverse2_parquet_round_trip(tmp_path: Path) -> None:
    traj, prob, _ = forecasts(2, 6, 60)
    prob[1] = 0.0  # no mass: uniform
    path = write_argoverse2(tmp_path / "sub.parquet", ["s-a", "s-b"], ["11", "22"], traj, prob)
    df = pd.read_parquet(path)
    assert list(df.columns) == [
        "scenario_id", "track_id", "probability", "predicted_trajectory_x",
        "predicted_trajectory_y",
    ]  # fmt: skip
    assert len(df) == 12
    for i, (sid, tid) in enumerate([("s-a", "11"), ("s-b", "22")]):
        mine = df[df.scenario_id == sid]
        assert set(mine.track_id) == {tid}
        assert mine.probability.sum() == pytest.approx(1.0)
        x = np.stack(mine.predicted_trajectory_x.to_numpy())
        y = np.stack(mine.predicted_trajectory_y.to_numpy())
        np.testing.assert_allclose(np.stack([x, y], -1), traj[i])
    np.testing.assert_allclose(df.probability[6:], 1 / 6)


@pytest.mark.faults
@pytest.mark.parametrize(
    ("writer", "steps", "wrong"), [("av1", 30, 60), ("av2", 60, 30), ("av2", 60, 50)]
)
def test_a_forecast_the_official_loader_would_reject_is_refused(
    tmp_path: Path, writer: str, steps: int, wrong: int
) -> None:
    """The official AV2 loader wants (K, 60, 2) per track (av2-api ChallengeSubmission), the
    AV1 one 30 steps: another horizon, or NaN, is refused and nothing is written."""
    path = tmp_path / "sub"

    def write(traj: np.ndarray, prob: np.ndarray) -> Path:
        if writer == "av1":
            return write_argoverse1(path, ["1", "2"], traj, prob)
        return write_argoverse2(path, ["s-a", "s-b"], ["11", "22"], traj, prob)

    traj, prob, _ = forecasts(2, 6, wrong)
    with pytest.raises(ValueError, match=f"have {steps} future steps.*these have {wrong}"):
        write(traj, prob)
    traj, prob, _ = forecasts(2, 6, steps)
    traj[1, 2, 5, 0] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        write(traj, prob)
    assert not path.exists() and list(tmp_path.iterdir()) == []
    assert write(*forecasts(2, 6, steps)[:2]).is_file()
