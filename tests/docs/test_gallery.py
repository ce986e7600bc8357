"""docs/gallery (``make gallery``): the committed images are what the script produces."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

GALLERY = Path(__file__).resolve().parents[2] / "docs" / "gallery"


def _script():
    spec = importlib.util.spec_from_file_location("make_gallery", GALLERY / "make_gallery.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _pixels(path):
    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"), dtype=np.int16)


def test_the_gallery_lists_every_committed_image():
    committed = {p.name for p in GALLERY.glob("*.png")}
    assert committed == set(_script().FIGURES)


@pytest.mark.slow
def test_committed_gallery_is_what_make_gallery_produces(tmp_path):
    written = _script().make_gallery(tmp_path)
    assert {p.name for p in written} == {p.name for p in GALLERY.glob("*.png")}
    for fresh in written:
        old, new = _pixels(GALLERY / fresh.name), _pixels(fresh)
        assert old.shape == new.shape, fresh.name
        # deterministic figures (Agg, no Software metadata): identical on the same
        # matplotlib/freetype; the tolerance only absorbs anti-aliasing differences
        differ = np.any(np.abs(old - new) > 16, axis=-1)
        assert differ.mean() < 1e-3, (fresh.name, differ.mean())
