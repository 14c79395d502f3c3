"""Image regression against cached references in tests/reference_images (pyvista's
``compare_images``, the measure pytest-pyvista uses). ``FVFVIZ_UPDATE_IMAGES=1`` rewrites them."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).parent / "reference_images"
#: pyvista.compare_images error above which an image counts as changed (pytest-pyvista's default)
IMAGE_THRESHOLD = 500.0


def _shrunk(img: np.ndarray, max_width: int | None) -> np.ndarray:
    """RGB, block-averaged by the integer factor that brings the width to ``max_width`` or less."""
    img = np.asarray(img)[..., :3].astype(np.float64)
    if max_width is None or img.shape[1] <= max_width:
        return img.astype(np.uint8)
    k = -(-img.shape[1] // max_width)
    h, w = img.shape[0] // k * k, img.shape[1] // k * k
    return img[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3)).round().astype(np.uint8)


def check_image(png: Path, name: str, *, max_width: int | None = None,
                reference: Path = REFERENCE) -> None:
    """Compare ``png`` (shrunk to ``max_width`` px, to keep the references small) with
    ``reference / NAME.png``."""
    import imageio.v3 as iio
    import pyvista as pv

    img = _shrunk(iio.imread(png), max_width)
    ref = reference / f"{name}.png"
    if os.environ.get("FVFVIZ_UPDATE_IMAGES") == "1":
        ref.parent.mkdir(parents=True, exist_ok=True)
        iio.imwrite(ref, img)
    assert ref.is_file(), f"missing reference image {ref}; run with FVFVIZ_UPDATE_IMAGES=1"
    expected = iio.imread(ref)[..., :3]
    assert expected.shape == img.shape, f"{name}: size {img.shape} != reference {expected.shape}"
    err = pv.compare_images(expected, img)
    assert err < IMAGE_THRESHOLD, f"{name}: image error {err:.1f} >= {IMAGE_THRESHOLD}"


#: A LIC image: at least this fraction of the surface's pixels differ from their 3x3 mean by
#: more than LIC_STREAK_LEVEL of that mean (streaks everywhere, also where the colour map is
#: dark). Measured on the vase: a real LIC 0.87 offscreen and 0.80 streamed to Chromium; the
#: tiled LIC of a reused render window 0.55; a colour map with flow lines or glyphs <= 0.17.
LIC_STREAK_FRACTION = 0.7
LIC_STREAK_LEVEL = 0.05


def lic_texture(img: np.ndarray) -> tuple[float, float]:
    """(fraction of the image the surface covers, fraction of its pixels in streaks) for an
    RGB(A) image of a surface on a white background; see :data:`LIC_STREAK_FRACTION`."""
    from scipy import ndimage

    a = np.asarray(img)[..., :3].astype(np.float64)
    lum = a.mean(axis=2)
    surface = (a.std(axis=2) > 10) | (lum < 200)
    surface = ndimage.binary_erosion(surface, iterations=3)  # not the silhouette's edge
    if surface.sum() < 100:
        return float(surface.mean()), 0.0
    mean = ndimage.uniform_filter(lum, 3)
    streak = np.abs(lum - mean) > LIC_STREAK_LEVEL * np.maximum(mean, 10.0)
    return float(surface.mean()), float(streak[surface].mean())


def object_mask(img: np.ndarray, *, bar_from: float = 0.86) -> np.ndarray:
    """Pixels of the rendered object on a white background: not near-white and left of the colour
    bar (which starts at ``bar_from`` of the width), eroded by 2 px (not the silhouette)."""
    from scipy import ndimage

    a = np.asarray(img)[..., :3].astype(np.float64)
    mask = a.min(axis=2) < 235
    mask[:, int(bar_from * a.shape[1]):] = False
    return ndimage.binary_erosion(mask, iterations=2)


def colormap_positions(img: np.ndarray, cmap: str = "viridis") -> np.ndarray:
    """Per pixel, the position in [0, 1] of the colour-map entry closest in chromaticity (colour
    direction: shading scales a colour, it does not turn it), shape (h, w)."""
    import matplotlib

    lut = matplotlib.colormaps[cmap](np.linspace(0.0, 1.0, 256))[:, :3]
    lut = lut / np.linalg.norm(lut, axis=1, keepdims=True)
    a = np.asarray(img)[..., :3].astype(np.float64).reshape(-1, 3)
    a = a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-9)
    idx = np.argmax(a @ lut.T, axis=1)
    return (idx / 255.0).reshape(np.asarray(img).shape[:2])


def dark_share(img: np.ndarray, cmap: str = "viridis", *, below: float = 0.1) -> float:
    """Share of the object's pixels whose colour lies in the lowest ``below`` of the colour map
    (1.0: the object is one dark colour; a readable norm is spread over the map)."""
    mask = object_mask(img)
    if mask.sum() < 100:
        return 1.0
    return float((colormap_positions(img, cmap)[mask] < below).mean())
