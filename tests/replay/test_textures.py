"""Texture library: photographs, seeded procedural textures, featureless paint."""

import numpy as np
import pytest

from replay import textures as tx


@pytest.mark.parametrize("name", tx.PHOTOS)
def test_photos_load_offline_as_rgb(name):
    t = tx.texture_for(name, {})
    assert t.image.dtype == np.uint8 and t.image.ndim == 3 and t.image.shape[2] == 3
    assert t.image.std() > 20 and not t.featureless
    assert t.tile_w == 1.0 and t.tile_h > 0


def test_procedural_textures_are_seeded():
    a = tx.make_texture({"kind": "noise", "seed": 3, "colour": [100, 120, 140], "contrast": 0.4})
    b = tx.make_texture({"kind": "noise", "seed": 3, "colour": [100, 120, 140], "contrast": 0.4})
    c = tx.make_texture({"kind": "noise", "seed": 4, "colour": [100, 120, 140], "contrast": 0.4})
    assert np.array_equal(a.image, b.image) and not np.array_equal(a.image, c.image)
    p1, p2 = tx.texture_for("poster_1", {}), tx.texture_for("poster_2", {})
    assert not np.array_equal(p1.image, p2.image)
    assert np.array_equal(p1.image, tx.texture_for("poster_1", {}).image)


def test_paint_is_one_colour_and_featureless():
    t = tx.texture_for("paint_beige", {})
    assert t.featureless
    assert (t.image == np.array(tx.PAINTS["beige"], np.uint8)).all()


def test_floor_is_mild():
    t = tx.texture_for("floor_yellow", {})
    grey = t.image.astype(float).mean(axis=2)
    assert grey.std() < 6  # low contrast, so that the floor offers (almost) no ORB features


@pytest.mark.parametrize(("spec", "msg"), [
    ({"kind": "marble"}, "kind must be one of"),
    ({"kind": "paint"}, "paint needs"),
    ({"kind": "paint", "colour": [1, 2, 300]}, "0..255"),
    ({"kind": "photo", "image": "mona_lisa"}, "image must be one of"),
    ({"kind": "noise", "scale": -1}, "scale must be"),
    ({"kind": "checker", "sqaure": 0.1}, "unknown field 'sqaure'"),
])
def test_bad_specs_are_rejected(spec, msg, tmp_path):
    with pytest.raises(ValueError, match=msg):
        tx.validate_spec(spec, tmp_path)
