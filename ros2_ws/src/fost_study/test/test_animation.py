"""The arm animation: frame count and timing, size bound, and the arm drawn where it is.

A synthetic 10 s run holds theta = (0, 0, 0) (arm stretched along +x) for the first half and
(pi/2, 0, 0) (straight up) for the second; the blue pixels of the first and last frames must
lie right of, resp. above, the base (the axes' data centre).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

PIL = pytest.importorskip('PIL')

from fost_study.analysis.animation import write_animation, write_animations  # noqa: E402
from fost_study.analysis.run import RunData  # noqa: E402
from PIL import Image  # noqa: E402


def _run(case_id: str = 'tracking_T10') -> RunData:
    t = np.arange(10_001) * 1e-3
    theta = np.zeros((t.size, 3))
    theta[t >= 5.0, 0] = math.pi / 2
    return RunData(t=t, r=theta.copy(), theta=theta, y=theta, u=theta, tau=theta, h=1e-3,
                   controller='fostfpid', study='tracking', case_id=case_id)


def _blue(frame: Image.Image) -> np.ndarray:
    rgb = np.asarray(frame.convert('RGB')).astype(int)
    mask = (abs(rgb[..., 0] - 31) < 30) & (abs(rgb[..., 1] - 119) < 30) & (
        abs(rgb[..., 2] - 180) < 30)
    ys, xs = np.nonzero(mask)
    return np.array([np.median(xs), np.median(ys)])


def test_ten_seconds_at_20_fps_under_5_mb(tmp_path: Path) -> None:
    """201 frames 50 ms apart, <= 5 MB; the arm points along +x, then up."""
    path = write_animation(_run(), tmp_path / 'arm.gif')
    assert path.stat().st_size <= 5 * 2**20
    im = Image.open(path)
    assert im.n_frames == 201 and im.info['duration'] == 50
    w, h = im.size
    first = _blue(im)
    im.seek(im.n_frames - 1)
    last = _blue(im)
    # axes centre (the base) is near the image centre; stretched right, then straight up
    assert first[0] > last[0] + 0.1 * w and last[1] < first[1] - 0.1 * h


def test_one_gif_per_case_and_bad_arguments(tmp_path: Path) -> None:
    """write_animations names arm_<case>.gif per case; fps <= 0 is refused."""
    files = write_animations([_run('a'), _run('b')], tmp_path, max_seconds=0.5)
    assert sorted(p.name for p in files) == ['arm_a.gif', 'arm_b.gif']
    assert Image.open(files[0]).n_frames == 11
    with pytest.raises(ValueError, match='fps'):
        write_animation(_run(), tmp_path / 'x.gif', fps=0.0)
