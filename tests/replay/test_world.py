"""World files: shipped worlds load; invalid files are rejected naming the line and the field."""

import textwrap

import numpy as np
import pytest

from replay.world import WorldError, load_world, parse_world, shipped_worlds

GOOD = textwrap.dedent("""\
    bounds: [0, 0, 4, 3]
    walls:
      - {polygon: [[0, 0], [4, 0], [4, 3], [0, 3]], thickness: 0.1, height: 0.5, texture: brick}
      - {from: [2, 0], to: [2, 2], thickness: 0.2, height: 0.5, texture: paint_white}
    objects:
      - {kind: cube, colour: red, size: 0.05, x: 1, y: 1}
      - {kind: star, colour: light green, size: 0.07, x: 3, y: 1, theta: 0.5, hollow: true}
    robot: {start: {x: 0.5, y: 0.5, theta: 1.0}}
    goals:
      goal: {x: 3.5, y: 2.5}
      other: {x: 1.0, y: 2.5, theta: -1.0}
    """)


def test_shipped_worlds_load():
    names = shipped_worlds()
    assert {"paper_env1", "paper_env2", "maze"} <= set(names)
    for n in names:
        w = load_world(n)
        assert "goal" in w.goals
        assert w.walls and w.bounds[2] > w.bounds[0]


def test_maze_has_the_reports_objects():
    w = load_world("maze")
    assert len(w.objects) == 10
    assert {o.colour for o in w.objects} == {"red", "green", "blue", "yellow", "purple", "orange", "light_green"}
    kinds = {o.kind for o in w.objects}
    assert {"cube", "ball"} <= kinds and any(o.hollow for o in w.objects)
    xmin, ymin, xmax, ymax = w.bounds
    assert xmax - xmin == pytest.approx(4.4) and ymax - ymin == pytest.approx(4.4)


def test_good_file_api():
    w = parse_world(GOOD, "good.yaml")
    assert len(w.walls) == 5  # closed polygon of 4 segments + 1
    assert w.walls[0].a == (0.0, 0.0) and w.walls[0].b == (4.0, 0.0)
    assert w.start == (0.5, 0.5, 1.0)
    assert w.goals == {"goal": (3.5, 2.5, None), "other": (1.0, 2.5, -1.0)}
    assert w.objects[1].colour == "light_green" and w.objects[1].hollow
    p = w.wall_polygons()[4]  # square caps: extends thickness / 2 beyond both ends
    assert p.shape == (4, 2)
    assert np.allclose(sorted(p[:, 0]), [1.9, 1.9, 2.1, 2.1])
    assert np.allclose(sorted(p[:, 1]), [-0.1, -0.1, 2.1, 2.1])


def test_occupancy_grid():
    w = parse_world(GOOD, "good.yaml")
    grid, origin = w.occupancy_grid(0.05)
    assert grid.dtype == np.uint8 and grid.shape == (60, 80) and origin == (0.0, 0.0)
    # the inner wall covers x in [1.9, 2.1], y in [0, 2.1]: column 40 (x 2.0-2.05) occupied at y = 1 m
    assert grid[20, 40] == 100 and grid[20, 39] == 100
    assert grid[20, 30] == 0  # free at x = 1.5
    assert grid[50, 40] == 0  # above the wall's end (y = 2.5)
    assert grid[20, 20] == 100  # the red cube at (1, 1)


@pytest.mark.parametrize(
    ("old", "new", "where"),
    [
        ("thickness: 0.2", "thickness: -1", "bad.yaml:4: walls[1].thickness: must be > 0"),
        ("texture: paint_white", "texture: no_such", "bad.yaml:4: walls[1].texture: unknown texture 'no_such'"),
        ("colour: red", "colour: pink", "bad.yaml:6: objects[0].colour: unknown colour 'pink'"),
        ("kind: cube", "kind: pyramid", "bad.yaml:6: objects[0].kind: unknown kind"),
        ("size: 0.05", "size: big", "bad.yaml:6: objects[0].size: must be a number"),
        ("goal: {x: 3.5, y: 2.5}", "goal: {x: 9.5, y: 2.5}", "bad.yaml:10: goals.goal: (9.5, 2.5) lies outside bounds"),
        ("goal: {x: 3.5, y: 2.5}", "goal: {x: 3.5, yy: 2.5}", "bad.yaml:10: goals.goal.yy: unknown field"),
        ("robot: {start: {x: 0.5, y: 0.5, theta: 1.0}}", "robot: {begin: {x: 0.5}}", "bad.yaml:8: robot.begin: unknown field"),
        ("bounds: [0, 0, 4, 3]", "bounds: [0, 0, 4]", "bad.yaml:1: bounds: must be [xmin, ymin, xmax, ymax]"),
        ("from: [2, 0], to: [2, 2]", "from: [2, 0], to: [2, 0]", "bad.yaml:4: walls[1].to: wall has zero length"),
    ],
)
def test_bad_file_names_line_and_field(old, new, where):
    assert old in GOOD
    with pytest.raises(WorldError) as e:
        parse_world(GOOD.replace(old, new), "bad.yaml")
    assert str(e.value).startswith(where), str(e.value)


def test_missing_required_and_syntax_error():
    with pytest.raises(WorldError, match=r"^bad.yaml:1: \(top level\): missing required field 'goals'"):
        parse_world(GOOD.split("goals:")[0], "bad.yaml")
    with pytest.raises(WorldError, match=r"^bad.yaml:3: walls\[0\]: missing required field 'height'"):
        parse_world(GOOD.replace("height: 0.5, texture: brick", "texture: brick"), "bad.yaml")
    with pytest.raises(WorldError, match=r"^bad.yaml:\d+: \(syntax\)"):
        parse_world(GOOD.replace("walls:", "walls: [", 1), "bad.yaml")


def test_load_by_path_and_relative_image(tmp_path):
    import cv2

    (tmp_path / "img").mkdir()
    cv2.imwrite(str(tmp_path / "img" / "pic.png"), np.full((8, 8, 3), 90, np.uint8))
    text = GOOD.replace("bounds:", "textures:\n  pic: {kind: image, path: img/pic.png}\nbounds:").replace("texture: brick", "texture: pic")
    f = tmp_path / "w.yaml"
    f.write_text(text)
    w = load_world(str(f))
    assert w.textures["pic"]["path"] == str(tmp_path / "img" / "pic.png")
    bad = tmp_path / "w2.yaml"
    bad.write_text(text.replace("img/pic.png", "img/missing.png"))
    with pytest.raises(WorldError, match=r"^w2.yaml:2: textures.pic: image file .* not found"):
        load_world(str(bad))
    with pytest.raises(FileNotFoundError, match="no shipped world"):
        load_world("no_such_world")


def test_object_pose_forms():
    w = parse_world(GOOD.replace("x: 1, y: 1}", "pose: {x: 1.5, y: 1.2, theta: 0.4}}"), "good.yaml")
    o = w.objects[0]
    assert (o.x, o.y, o.theta) == (1.5, 1.2, 0.4)
    with pytest.raises(WorldError, match=r"^bad.yaml:6: objects\[0\].x: give either pose or x/y/theta"):
        parse_world(GOOD.replace("x: 1, y: 1}", "x: 1, pose: {x: 1.5, y: 1.2}}"), "bad.yaml")
    with pytest.raises(WorldError, match=r"^bad.yaml:6: objects\[0\]: missing required field 'y'"):
        parse_world(GOOD.replace("x: 1, y: 1}", "x: 1}"), "bad.yaml")
