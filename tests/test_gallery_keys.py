"""The key that Figs. 7-9 append under their panels (``add_key``): the panels stay pixel for
pixel what the renderer wrote (no resampling by matplotlib), and the key is a band below them
that is not blank."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from .test_gallery_claims import load


@pytest.mark.parametrize("stem, options", [("plot_fig07", {"ncol": 2}), ("plot_fig08", {}),
                                           ("plot_fig09", {})])
def test_key_keeps_the_panels_pixel_exact(stem: str, options: dict, tmp_path: Path) -> None:
    import imageio.v3 as iio

    g = load(stem, "add_key")
    img = (np.random.default_rng(0).random((300, 500, 3)) * 255).astype(np.uint8)
    path = tmp_path / "panels.png"
    iio.imwrite(path, img)
    g.add_key(path, [("source", "#e41a1c", 26), ("sink", "#2b8cff", 26)], **options)
    out = np.asarray(iio.imread(path))[..., :3].astype(int)
    assert out.shape[1] == img.shape[1] and out.shape[0] > img.shape[0]
    assert np.array_equal(out[:img.shape[0]], img), "the panels were resampled"
    band = out[img.shape[0]:]
    assert (band < 128).any(axis=2).sum() > 50, "the key band is blank"
    red = (band[..., 0] > 200) & (band[..., 1] < 60) & (band[..., 2] < 60)
    assert red.sum() > 20, "the first entry's marker is not drawn in its colour"
