"""The figures' own pieces (cosim.plots): curves thinned to what a figure's pixels show, and
the PNG files written from the drawn pixels."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from cosim import plots


def test_thinned_keeps_each_pixel_columns_first_last_lowest_and_highest_point() -> None:
    rng = np.random.default_rng(1)
    x = np.sort(rng.uniform(0.0, 9.0, 20_000))
    y = np.sin(x) + 0.1 * rng.standard_normal(x.size)
    bins = 880
    xs, ys = plots.thinned(x, y, bins)
    assert 2 * bins <= len(xs) <= 4 * bins
    keep = np.searchsorted(x, xs)
    assert np.array_equal(x[keep], xs) and np.array_equal(y[keep], ys)  # points of the curve
    assert np.all(np.diff(xs) > 0)
    col = np.minimum((x - x[0]) / (x[-1] - x[0]) * bins, bins - 1).astype(int)
    kept_col = col[keep]
    for c in rng.choice(np.unique(col), 50, replace=False):
        mine, theirs = y[col == c], ys[kept_col == c]
        assert theirs.min() == mine.min() and theirs.max() == mine.max()
        assert theirs[0] == mine[0] and theirs[-1] == mine[-1]


def test_a_short_curve_or_one_with_gaps_is_drawn_as_it_is() -> None:
    x = np.linspace(0, 1, 100)
    assert plots.thinned(x, x, 880)[0] is x
    x = np.linspace(0, 1, 10_000)
    y = x.copy()
    y[5] = np.nan
    assert plots.thinned(x, y, 880)[1] is y


def test_png_bytes_hold_the_pixels_and_the_resolution() -> None:
    rng = np.random.default_rng(2)
    rgba = rng.integers(0, 256, (37, 53, 4), dtype=np.uint8)
    for opaque in (False, True):
        if opaque:
            rgba[:, :, 3] = 255
        with Image.open(io.BytesIO(plots.png_bytes(rgba, dpi=110))) as im:
            im.load()
            assert im.size == (53, 37) and im.mode == ("RGB" if opaque else "RGBA")
            assert np.array_equal(np.asarray(im), rgba[:, :, :3] if opaque else rgba)
            assert abs(im.info["dpi"][0] - 110) < 0.01 and abs(im.info["dpi"][1] - 110) < 0.01
