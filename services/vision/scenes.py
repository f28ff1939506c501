"""Random scenes from the simulator for training and benchmarking the recognizer.

A scene is one target object of a given colour and shape on a yellow or grey floor, seen from a random
robot pose at a given distance and bearing (inside the field of view, or cut by the image border), with
walls behind it, clutter (other objects beside and behind) and random lighting. The robot, the camera and
the sensor model are the simulator's (`replay.render`); only the world is made up here.

Two splits keep training and evaluation disjoint: `train` draws the lighting from a few fixed levels,
`test` draws it uniformly *between* them (never within `LIGHT_GAP` of a training level), and the two use
different seeds, so no test pose or lighting is ever a training one.

Shapes: the world file's kinds (`replay.world.OBJECT_KINDS`) with a hollow flag; a shape name is the kind,
prefixed `hollow_` for hollow objects (`hollow_cube` is always hollow), e.g. `hollow_star`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from replay.render import RgbdCamera, Scene, camera_pose
from replay.world import COLOURS, Lights, PointLight, Wall, World, WorldObject
from runtime.camera import CameraModel

#: the shapes of the simulator's objects (solid kinds, and the report's hollow ones)
SHAPES: tuple[str, ...] = ("cube", "ball", "cylinder", "triangle", "cross", "star",
                           "hollow_cube", "hollow_triangle", "hollow_cross", "hollow_star")
#: edge / diameter [m] per kind (the maze's sizes)
SIZES = {"cube": 0.05, "ball": 0.045, "cylinder": 0.05, "triangle": 0.06, "cross": 0.06, "star": 0.07,
         "hollow_cube": 0.05}
TRAIN_AMBIENT = (0.45, 0.6, 0.75)
TRAIN_INTENSITY = (0.3, 0.45)
LIGHT_GAP = 0.025
WALL_TEXTURES = ("wood", "board", "brick", "paint_white", "paint_beige", "paint_blue", "noise")
EXTRA_TEXTURES = {
    "wood": {"kind": "noise", "colour": [205, 175, 135], "contrast": 0.22, "scale": 0.03, "seed": 5, "tile": [1.0, 1.0]},
    "board": {"kind": "noise", "colour": [225, 225, 220], "contrast": 0.12, "scale": 0.05, "seed": 6, "tile": [1.0, 1.0]},
}


def shape_name(kind: str, hollow: bool) -> str:
    """The shape of a world object: its kind, `hollow_` + kind when hollow."""
    if kind == "hollow_cube" or not hollow:
        return kind
    return f"hollow_{kind}"


def kind_of(shape: str) -> tuple[str, bool]:
    """(world kind, hollow) of a shape name."""
    if shape == "hollow_cube":
        return "hollow_cube", True
    if shape.startswith("hollow_"):
        return shape[len("hollow_"):], True
    return shape, False


def object_label(colour: str, shape: str) -> str:
    return f"{colour}_{shape}"


@dataclass
class SceneSpec:
    world: World
    target: WorldObject
    pose: tuple[float, float, float]  # robot base in the world [m, m, rad]
    distance: float  # camera to the target's centre, on the floor [m]
    bearing: float  # target direction from the camera's heading [rad], left positive
    partial: bool
    floor: str
    ambient: float


def _light_level(rng: np.random.Generator, split: str, train: tuple[float, ...], lo: float, hi: float) -> float:
    if split == "train":
        return float(rng.choice(train))
    while True:
        v = float(rng.uniform(lo, hi))
        if min(abs(v - t) for t in train) >= LIGHT_GAP:
            return v


def random_scene(rng: np.random.Generator, colour: str, shape: str, split: str = "test",
                 distance: tuple[float, float] = (0.35, 1.0), partial_prob: float = 0.15, clutter: int = 3,
                 floor: str | None = None, hfov: float = 2 * math.atan(320 / 525.0),
                 cam_x: float = 0.08) -> SceneSpec:
    """A random scene with a target of `colour` and `shape` at a camera distance drawn from `distance`."""
    if split not in ("train", "test"):
        raise ValueError(f"split must be train or test, got {split!r}")
    kind, hollow = kind_of(shape)
    size = SIZES[kind] * float(rng.uniform(0.9, 1.1))
    d = float(rng.uniform(*distance))
    half = hfov / 2
    ang = math.atan2(size * 0.7, d)  # angular half-size of the object
    partial = bool(rng.random() < partial_prob)
    if partial:  # centre near the border: 20 - 60 % of the object outside
        bearing = float(rng.choice([-1, 1])) * (half + ang * float(rng.uniform(-0.6, 0.2)))
    else:
        bearing = float(rng.uniform(-(half - 1.6 * ang), half - 1.6 * ang)) * 0.95
    heading = float(rng.uniform(-math.pi, math.pi))
    ox, oy = 0.0, 0.0
    view = heading + bearing  # direction camera -> object
    cx, cy = ox - d * math.cos(view), oy - d * math.sin(view)
    bx, by = cx - cam_x * math.cos(heading), cy - cam_x * math.sin(heading)
    target = WorldObject("target", kind, colour, size, ox, oy, float(rng.uniform(-math.pi, math.pi)), hollow)
    objects = [target]
    # clutter: beside the target (at least 12 cm away) or behind it, never between it and the camera
    names = list(COLOURS)
    for k in range(int(rng.integers(0, clutter + 1))):
        for _ in range(20):
            behind = float(rng.uniform(-0.05, 0.8))
            side = float(rng.uniform(-0.5, 0.5))
            px = ox + behind * math.cos(view) - side * math.sin(view)
            py = oy + behind * math.sin(view) + side * math.cos(view)
            if math.hypot(px - ox, py - oy) < 0.14 or math.hypot(px - cx, py - cy) < d + 0.02 and behind < 0.05:
                continue
            if any(math.hypot(px - o.x, py - o.y) < 0.12 for o in objects):
                continue
            sk, sh_ = kind_of(str(rng.choice(SHAPES)))
            objects.append(WorldObject(f"clutter{k}", sk, str(rng.choice(names)), SIZES[sk], px, py,
                                       float(rng.uniform(-math.pi, math.pi)), sh_))
            break
    # walls behind (and sometimes to one side)
    walls = []
    back = d + float(rng.uniform(0.3, 1.3))
    wx, wy = cx + back * math.cos(view), cy + back * math.sin(view)
    tang = view + math.pi / 2 + float(rng.uniform(-0.5, 0.5))
    L = float(rng.uniform(1.5, 3.0))
    tex = [str(rng.choice(WALL_TEXTURES)) for _ in range(2)]
    walls.append(Wall((wx - L / 2 * math.cos(tang), wy - L / 2 * math.sin(tang)),
                      (wx + L / 2 * math.cos(tang), wy + L / 2 * math.sin(tang)), 0.05, 0.4, tex[0]))
    if rng.random() < 0.5:
        s = float(rng.choice([-1, 1]))
        off = float(rng.uniform(0.25, 0.6))
        ax_, ay_ = ox - s * off * math.sin(view), oy + s * off * math.cos(view)
        walls.append(Wall((ax_ - 0.6 * math.cos(view), ay_ - 0.6 * math.sin(view)),
                          (ax_ + 1.0 * math.cos(view), ay_ + 1.0 * math.sin(view)), 0.05, 0.4, tex[1]))
    xs = [p for w in walls for p in (w.a[0], w.b[0])] + [bx, ox]
    ys = [p for w in walls for p in (w.a[1], w.b[1])] + [by, oy]
    bounds = (min(xs) - 1.0, min(ys) - 1.0, max(xs) + 1.0, max(ys) + 1.0)
    ambient = _light_level(rng, split, TRAIN_AMBIENT, 0.38, 0.82)
    lights = []
    for _ in range(int(rng.integers(1, 4))):
        lights.append(PointLight(float(rng.uniform(bounds[0], bounds[2])), float(rng.uniform(bounds[1], bounds[3])),
                                 float(rng.uniform(2.0, 2.8)), _light_level(rng, split, TRAIN_INTENSITY, 0.2, 0.6),
                                 3.0))
    floor_tex = floor or str(rng.choice(["floor_yellow", "floor_grey"]))
    world = World(f"scene_{split}", None, bounds, walls, objects, [], (bx, by, heading), {"goal": (ox, oy, None)},
                  floor_tex, Lights(ambient, tuple(lights)), dict(EXTRA_TEXTURES))
    return SceneSpec(world, target, (bx, by, heading), d, bearing, partial, floor_tex, ambient)


def render(spec: SceneSpec, camera: CameraModel, rng: np.random.Generator, with_mask: bool = False):
    """Noisy (rgb, depth [m]) of the scene from its pose, and (with_mask) the target's visible pixels."""
    scene = Scene(spec.world)
    cam = RgbdCamera(scene, camera)
    T = camera_pose(*spec.pose, camera.T_base_camera)
    rgb, depth = cam.capture(T, rng)
    if not with_mask:
        return rgb, depth, None
    ideal = cam.ideal(T)
    other = copy.copy(scene)
    t = spec.target
    other.faces = [f for f in scene.faces if not f.label.startswith(f"{t.id}.")]
    other.spheres = [s for s in scene.spheres
                     if not (abs(s.centre[0] - t.x) < 1e-9 and abs(s.centre[1] - t.y) < 1e-9)]
    other._stack()
    from replay.render import Renderer

    without = Renderer(other, camera).render(T)
    mask = ideal.depth < without.depth - 1e-4
    return rgb, depth, mask
