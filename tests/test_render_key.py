"""The key (legend) that figures append under their panels (``fvfviz.render.add_key``, used by
Figs. 7-9): the panels stay pixel for pixel what the renderer wrote (no resampling by
matplotlib), each entry's marker is drawn in its colour, rows follow ``ncol``, and bad input is
refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
iio = pytest.importorskip("imageio.v3")

from fvfviz.render import add_key  # noqa: E402

RED, BLUE = "#e41a1c", "#2b8cff"


def _panels(tmp_path: Path, shape: tuple[int, int] = (300, 900)) -> tuple[Path, np.ndarray]:
    img = (np.random.default_rng(0).random((*shape, 3)) * 255).astype(np.uint8)
    path = tmp_path / "panels.png"
    iio.imwrite(path, img)
    return path, img


def _band(path: Path, img: np.ndarray) -> np.ndarray:
    out = np.asarray(iio.imread(path))[..., :3].astype(int)
    assert out.shape[1] == img.shape[1] and out.shape[0] > img.shape[0]
    assert np.array_equal(out[:img.shape[0]], img), "the panels were resampled"
    return out[img.shape[0]:]


def _red(band: np.ndarray) -> np.ndarray:
    """The pixels of :data:`RED` (anti-aliased edges excluded)."""
    return (band[..., 0] > 200) & (band[..., 1] < 60) & (band[..., 2] < 60)


def _blue(band: np.ndarray) -> np.ndarray:
    """The pixels of :data:`BLUE` (anti-aliased edges excluded)."""
    return (band[..., 2] > 200) & (band[..., 0] < 90) & (band[..., 1] > 100)


def test_key_keeps_the_panels_pixel_exact_and_draws_each_marker(tmp_path: Path) -> None:
    path, img = _panels(tmp_path)
    add_key(path, [("source", RED, 26), ("sink", BLUE, 26), ("$N_D$ text only", None, 0)])
    band = _band(path, img)
    assert (band < 128).any(axis=2).sum() > 50, "the key band is blank"
    red = _red(band)
    blue = _blue(band)
    assert red.sum() > 100 and blue.sum() > 100, "a marker is not drawn in its colour"
    # one row: the two markers side by side, at the same height
    ry, rx = np.nonzero(red)
    by, bx = np.nonzero(blue)
    assert abs(ry.mean() - by.mean()) < 3 and bx.mean() > rx.mean() + 20


def test_key_rows_follow_ncol(tmp_path: Path) -> None:
    path, img = _panels(tmp_path)
    add_key(path, [("source", RED, 26), ("sink", BLUE, 26)], ncol=1)
    band = _band(path, img)
    red = _red(band)
    blue = _blue(band)
    # two rows: a taller band than one row, and the second marker below the first
    (tmp_path / "one").mkdir()
    path1, _ = _panels(tmp_path / "one")
    add_key(path1, [("source", RED, 26), ("sink", BLUE, 26)])
    assert band.shape[0] > _band(path1, img).shape[0] + 20
    assert np.nonzero(blue)[0].mean() > np.nonzero(red)[0].mean() + 20


def test_key_wider_than_the_figure_is_shrunk_to_fit(tmp_path: Path) -> None:
    """A key longer than the figure is wide keeps both ends: the first marker (at the left)
    and the last label's end are in the image."""
    path, img = _panels(tmp_path, (200, 400))
    add_key(path, [("source", RED, 26), ("a long label that does not fit at 28 px", BLUE, 26)])
    band = _band(path, img)
    red = _red(band)
    assert red.sum() > 50, "the first marker is cut off"
    ink = np.nonzero((band < 128).all(axis=2).any(axis=0))[0]
    assert ink.min() > 0 and ink.max() < img.shape[1] - 1, "the key runs off the image"


def test_key_with_a_very_long_label_is_still_drawn(tmp_path: Path) -> None:
    """Fig. 9's key, wider than the figure at the titles' size (the markers and gaps do not
    shrink with the font, so one rescaling is not enough): the key is drawn, inside the image."""
    path, img = _panels(tmp_path, (300, 2560))
    add_key(path, [("start of a measured flow line", "white", 14), ("its end", RED, 16),
                   ("top: FVF, bottom: [BCBSG10]; titles: distortion (mean edge lengths); "
                    "colour: \u2223V\u2223 of the field scaled to RMS 1", None, 0)])
    band = _band(path, img)
    red = _red(band)
    assert red.sum() > 20, "the key was dropped"
    ink = np.nonzero((band < 128).all(axis=2).any(axis=0))[0]
    assert ink.min() > 0 and ink.max() < img.shape[1] - 1, "the key runs off the image"


def test_key_line_entries_are_lines(tmp_path: Path) -> None:
    """A ``"line"`` entry is a short horizontal line of its colour and width (not a disc): its
    red pixels span several times the width they are high."""
    path, img = _panels(tmp_path)
    add_key(path, [("unstable separatrix", RED, 6, "line"), ("sink", BLUE, 26)])
    band = _band(path, img)
    red = _red(band)
    ys, xs = np.nonzero(red)
    assert xs.size > 50 and np.ptp(xs) > 4 * np.ptp(ys) and np.ptp(ys) <= 10


def test_key_refuses_bad_input(tmp_path: Path) -> None:
    path, img = _panels(tmp_path)
    with pytest.raises(ValueError, match="a key entry is"):
        add_key(path, [("source", RED)])
    with pytest.raises(ValueError, match="at least one"):
        add_key(path, [])
    with pytest.raises(ValueError, match="ncol must be a positive"):
        add_key(path, [("source", RED, 26)], ncol=0)
    assert np.array_equal(np.asarray(iio.imread(path))[..., :3], img), "the PNG was changed"
