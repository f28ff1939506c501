"""Training from labelled pictures: the folder layout, the model file, robotctl vision train, errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from vision_helpers import CAM, capture, in_base, obj, world

from vision.core import Frame, Recognizer
from vision.simdata import generate
from vision.train import ModelError, TrainingError, load_model, load_pictures, parse_label, save_picture


def test_labels_are_colour_then_shape():
    assert parse_label("light_green_cylinder") == ("light_green", "cylinder")
    assert parse_label("orange_hollow_star") == ("orange", "hollow_star")
    assert parse_label("red") == ("red", None)
    with pytest.raises(TrainingError, match="colour"):
        parse_label("pink_cube")


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    """Simulator pictures of 3 colours x 3 shapes, 6 each (the train split)."""
    d = tmp_path_factory.mktemp("train")
    s = generate(d, per_label=6, colours=("red", "blue", "yellow"), shapes=("cube", "ball", "hollow_star"))
    assert s["pictures"] >= 50
    return d


def test_robotctl_vision_train_writes_a_model_the_recognizer_uses(small_set, tmp_path):
    out = tmp_path / "model.json"
    r = subprocess.run([sys.executable, "-m", "robotctl", "vision", "train", str(small_set), "--out", str(out),
                        "--json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout.strip().splitlines()[-1])
    assert set(rep["colour_pixels"]) == {"red", "blue", "yellow"}
    assert set(rep["shape_samples"]) == {"cube", "ball", "hollow_star"}
    assert out.stat().st_size < 100_000  # a small file
    model = load_model(out)
    assert model.colour.names == ["red", "blue", "yellow"]
    assert sorted(model.shape.names) == ["ball", "cube", "hollow_star"]
    rec = Recognizer(model, rng=np.random.default_rng(0))
    res = rec.process(Frame(*capture(world([obj("cube", "blue", 0.6, 0.0)])), CAM))
    assert [d.label for d in res.detections] == ["blue_cube"]
    assert float(np.hypot(*(res.detections[0].position_base[:2] - in_base((0, 0, 0), 0.6, 0.0)))) < 0.03


def test_colour_only_pictures_train_colour_but_not_shape(tmp_path):
    rgb, _ = capture(world([obj("cube", "red", 0.5, 0.0)]))
    for i in range(3):
        save_picture(tmp_path / "red", f"{i}", rgb)
    pics = load_pictures(tmp_path)
    assert len(pics) == 3 and pics[0].depth is None and pics[0].mask is None
    from vision.train import train

    with pytest.raises(TrainingError, match="depth"):
        train(pics, CAM)


def test_bad_folders_and_model_files_say_why(tmp_path):
    with pytest.raises(TrainingError, match="no pictures"):
        load_pictures(tmp_path)
    (tmp_path / "red_cube").mkdir()
    (tmp_path / "red_cube" / "a.png").write_bytes(b"not a png")
    with pytest.raises(TrainingError, match="a.png: not a readable image"):
        load_pictures(tmp_path)
    with pytest.raises(ModelError, match="no vision model"):
        load_model(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(ModelError, match="not a vision model"):
        load_model(bad)
    r = subprocess.run([sys.executable, "-m", "robotctl", "vision", "train", str(tmp_path / "nowhere")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "is not a folder" in r.stderr
