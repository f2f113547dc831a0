import numpy as np
import pytest

from libcal.verification import PredictionFigures, prediction_crb_rms


def test_figures_summarise_errors() -> None:
    f = PredictionFigures.from_errors(np.array([0.0, 3.0, 4.0]))
    assert f.n == 3 and f.max == 4.0
    assert f.mean == pytest.approx(7 / 3) and f.rms == pytest.approx(np.sqrt(25 / 3))
    with pytest.raises(ValueError, match="at least one"):
        PredictionFigures.from_errors(np.array([]))


def test_crb_scales_with_noise_and_pose_count(paper, paper_poses) -> None:
    true, _ = paper
    held = paper_poses[200:]
    b80 = prediction_crb_rms(true, paper_poses[:80], 0.02, held)
    assert prediction_crb_rms(true, paper_poses[:80], 0.04, held) == pytest.approx(2 * b80)
    b160 = prediction_crb_rms(true, paper_poses[:160], 0.02, held)
    assert 0.55 * b80 < b160 < 0.85 * b80
