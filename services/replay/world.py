"""Simulator world: load and validate a world YAML file (docs/interfaces.md, "World files").

Units are metres and radians; everything here is in the simulator's *world* frame (x, y on the
floor, z up), which is separate from the robot's `map` frame.

File format (all keys except `bounds`, `walls`, `robot` and `goals` optional)::

    name: maze                      # defaults to the file stem
    notes: free text
    bounds: [xmin, ymin, xmax, ymax]
    textures:                       # named texture definitions, see replay.textures
      wood: {kind: noise, colour: [150, 110, 70], contrast: 0.3, scale: 0.05, seed: 3}
    floor: {texture: floor_yellow}
    lights:
      ambient: 0.45                 # fraction of full brightness everywhere
      points:
        - {x: 1.0, y: 1.0, z: 2.5, intensity: 0.8, falloff: 3.0}
    walls:
      - {from: [0, 0], to: [4, 0], thickness: 0.1, height: 1.0, texture: brick}
      - {polygon: [[0, 0], [4, 0], [4, 4]], closed: true, thickness: 0.1, height: 1.0, texture: paint_white}
        # optional per-face overrides: texture_left, texture_right (left/right of a -> b), texture_caps
    posters:                        # flat pictures hung on walls; not obstacles
      - {x: 2.0, y: 0.06, theta: 1.5708, width: 0.8, height: 0.6, z: 0.3, texture: astronaut}
        # (x, y) centre on the wall face, theta the direction the picture faces, z its bottom edge
    objects:
      - {kind: cube, colour: red, size: 0.05, x: 1.0, y: 2.0, theta: 0.3}
      - {kind: ball, colour: blue, size: 0.045, pose: {x: 2.0, y: 1.0}}   # pose: {...} also accepted
        # kinds: cube, ball, cylinder, triangle, cross, star, hollow_cube; `hollow: true` marks shapes
        # the depth camera cannot see (default true for hollow_cube); `id` defaults to kind_index
    robot: {start: {x: 0.5, y: 0.5, theta: 0.0}}
    goals:
      goal: {x: 3.5, y: 3.5, theta: 1.57}   # theta optional
    waypoints:                      # named paths for recorded sequences (robotctl sim --tum --path NAME)
      loop: [[0.5, 0.5, 0.0], [3.5, 0.5, 1.57], [3.5, 3.5, 3.14]]

A wall is a thick vertical box around the segment a -> b, extended by thickness/2 beyond each end
("square caps") so that walls meeting at a corner close it. Errors name the file, the line and the
field: ``maze.yaml:12: walls[3].thickness: must be > 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

WORLDS_DIR = Path(__file__).resolve().parent / "worlds"

#: the report's 7 object colours as RGB (uint8)
COLOURS: dict[str, tuple[int, int, int]] = {
    "red": (205, 30, 35),
    "green": (20, 140, 50),
    "blue": (25, 60, 190),
    "yellow": (235, 200, 20),
    "purple": (120, 40, 150),
    "orange": (240, 120, 20),
    "light_green": (130, 215, 90),
}
_COLOUR_ALIASES = {"light green": "light_green", "lightgreen": "light_green"}

OBJECT_KINDS = ("cube", "ball", "cylinder", "triangle", "cross", "star", "hollow_cube")


class WorldError(ValueError):
    """A world file is invalid; the message names file, line and field."""


@dataclass(frozen=True)
class Wall:
    """Thick vertical wall around segment a -> b [m]; texture names (see replay.textures)."""

    a: tuple[float, float]
    b: tuple[float, float]
    thickness: float
    height: float
    texture: str
    texture_left: str | None = None  # face on the left of a -> b; None = `texture`
    texture_right: str | None = None
    texture_caps: str | None = None

    def polygon(self) -> np.ndarray:
        """Footprint rectangle (4, 2) in world frame, counter-clockwise, square caps."""
        a = np.asarray(self.a, float)
        b = np.asarray(self.b, float)
        d = b - a
        length = float(np.hypot(*d))
        u = d / length if length > 0 else np.array([1.0, 0.0])
        n = np.array([-u[1], u[0]])  # left normal
        h = 0.5 * self.thickness
        a2 = a - u * h
        b2 = b + u * h
        return np.array([a2 - n * h, b2 - n * h, b2 + n * h, a2 + n * h])


@dataclass(frozen=True)
class Poster:
    """Flat picture on a wall: centre (x, y) [m], facing direction theta [rad], bottom edge z [m]."""

    x: float
    y: float
    theta: float
    width: float
    height: float
    z: float
    texture: str


@dataclass(frozen=True)
class WorldObject:
    """An object on the floor: size is the edge / diameter [m], pose (x, y, theta) of its centre."""

    id: str
    kind: str
    colour: str
    size: float
    x: float
    y: float
    theta: float
    hollow: bool

    @property
    def rgb(self) -> tuple[int, int, int]:
        return COLOURS[self.colour]

    def footprint(self, n_circle: int = 24) -> np.ndarray:
        """Outline on the floor (K, 2) in world frame, counter-clockwise (balls/cylinders as polygons)."""
        return object_outline(self.kind, self.size, self.x, self.y, self.theta, n_circle)

    def height(self) -> float:
        """Height of the object's top [m]."""
        return self.size


def object_outline(kind: str, size: float, x: float, y: float, theta: float, n_circle: int = 24) -> np.ndarray:
    """Floor outline (K, 2) of an object of `kind` and `size` [m] at pose (x, y, theta)."""
    h = 0.5 * size
    if kind in ("cube", "hollow_cube"):
        p = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    elif kind in ("ball", "cylinder"):
        t = np.linspace(0.0, 2 * math.pi, n_circle, endpoint=False)
        p = h * np.stack([np.cos(t), np.sin(t)], axis=1)
    elif kind == "triangle":
        t = np.array([90.0, 210.0, 330.0]) * math.pi / 180
        p = h * np.stack([np.cos(t), np.sin(t)], axis=1)
    elif kind == "cross":
        w = h / 3
        p = np.array([[w, -h], [w, -w], [h, -w], [h, w], [w, w], [w, h],
                      [-w, h], [-w, w], [-h, w], [-h, -w], [-w, -w], [-w, -h]])
    elif kind == "star":
        t = np.arange(10) * math.pi / 5 + math.pi / 2
        r = np.where(np.arange(10) % 2 == 0, h, 0.45 * h)
        p = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    else:
        raise ValueError(f"unknown object kind {kind!r}")
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, -s], [s, c]])
    return p @ R.T + np.array([x, y])


@dataclass(frozen=True)
class PointLight:
    """Point light at (x, y, z) [m]; brightness intensity / (1 + (d / falloff)^2)."""

    x: float
    y: float
    z: float
    intensity: float
    falloff: float


@dataclass(frozen=True)
class Lights:
    ambient: float = 0.5
    points: tuple[PointLight, ...] = ()


@dataclass
class World:
    """A loaded, validated world. All geometry in the world frame [m, rad]."""

    name: str
    path: Path | None
    bounds: tuple[float, float, float, float]
    walls: list[Wall]
    objects: list[WorldObject]
    posters: list[Poster]
    start: tuple[float, float, float]
    goals: dict[str, tuple[float, float, float | None]]
    floor_texture: str = "floor_yellow"
    lights: Lights = field(default_factory=Lights)
    textures: dict[str, dict[str, Any]] = field(default_factory=dict)
    notes: str = ""
    # named paths for recorded sequences: name -> [(x, y, theta), ...] (robotctl sim --tum --path NAME)
    waypoints: dict[str, list[tuple[float, float, float]]] = field(default_factory=dict)

    def wall_polygons(self) -> list[np.ndarray]:
        """Thick walls as closed footprint polygons (K, 2) in world frame, counter-clockwise."""
        return [w.polygon() for w in self.walls]

    def obstacle_polygons(self) -> list[np.ndarray]:
        """Every footprint that blocks the robot: walls, then objects (convex outlines for concave shapes)."""
        out = self.wall_polygons()
        for o in self.objects:
            out.append(o.footprint())
        return out

    def occupancy_grid(self, resolution: float = 0.05, include_objects: bool = True) -> tuple[np.ndarray, tuple[float, float]]:
        """Rasterise walls (and objects) over `bounds`.

        Returns (grid, origin_xy): grid uint8 (H, W), 100 = occupied, 0 = free; cell [i, j] covers
        x in origin_x + [j, j+1) * resolution, y in origin_y + [i, i+1) * resolution (row 0 at ymin).
        A cell is occupied when any part of it is covered (polygons drawn with their outline).
        """
        import cv2

        if resolution <= 0:
            raise ValueError("resolution must be > 0")
        xmin, ymin, xmax, ymax = self.bounds
        W = int(math.ceil((xmax - xmin) / resolution - 1e-9))
        H = int(math.ceil((ymax - ymin) / resolution - 1e-9))
        grid = np.zeros((H, W), np.uint8)
        polys = self.obstacle_polygons() if include_objects else self.wall_polygons()
        shift = 4
        for p in polys:
            q = (p - np.array([xmin, ymin])) / resolution - 0.5  # cell centres at integer coords
            qi = np.round(q * (1 << shift)).astype(np.int32).reshape(-1, 1, 2)
            cv2.fillPoly(grid, [qi], 100, lineType=cv2.LINE_8, shift=shift)
            cv2.polylines(grid, [qi], True, 100, 1, lineType=cv2.LINE_8, shift=shift)
        return grid, (xmin, ymin)

    def goal(self, name: str = "goal") -> tuple[float, float, float | None]:
        if name not in self.goals:
            raise KeyError(f"world {self.name!r} has no goal {name!r}; goals: {sorted(self.goals)}")
        return self.goals[name]


# ---------------------------------------------------------------------------------------------
# loading with line-accurate errors


class _Node:
    """A yaml node with its field path, for error messages."""

    def __init__(self, node: yaml.Node, path: str, fname: str):
        self.node = node
        self.path = path
        self.fname = fname

    @property
    def line(self) -> int:
        return self.node.start_mark.line + 1

    def fail(self, msg: str) -> WorldError:
        where = self.path or "(top level)"
        return WorldError(f"{self.fname}:{self.line}: {where}: {msg}")

    def child(self, node: yaml.Node, key: str | int) -> _Node:
        if isinstance(key, int):
            p = f"{self.path}[{key}]"
        else:
            p = f"{self.path}.{key}" if self.path else key
        return _Node(node, p, self.fname)

    def mapping(self, required: tuple[str, ...] = (), optional: tuple[str, ...] = ()) -> dict[str, _Node]:
        if not isinstance(self.node, yaml.MappingNode):
            raise self.fail("must be a mapping")
        out: dict[str, _Node] = {}
        allowed = set(required) | set(optional)
        for k, v in self.node.value:
            if not isinstance(k, yaml.ScalarNode):
                raise _Node(k, self.path, self.fname).fail("keys must be plain names")
            key = str(k.value)
            if key in out:
                raise self.child(k, key).fail("duplicate key")
            if allowed and key not in allowed:
                raise self.child(k, key).fail(f"unknown field (allowed: {', '.join(sorted(allowed))})")
            out[key] = self.child(v, key)
        for r in required:
            if r not in out:
                raise self.fail(f"missing required field {r!r}")
        return out

    def free_mapping(self) -> dict[str, _Node]:
        return self.mapping()

    def seq(self, min_len: int = 0) -> list[_Node]:
        if not isinstance(self.node, yaml.SequenceNode):
            raise self.fail("must be a list")
        if len(self.node.value) < min_len:
            raise self.fail(f"must have at least {min_len} entries")
        return [self.child(v, i) for i, v in enumerate(self.node.value)]

    def scalar(self) -> Any:
        if not isinstance(self.node, yaml.ScalarNode):
            raise self.fail("must be a single value")
        return yaml.safe_load(yaml.serialize(self.node)) if self.node.tag != "tag:yaml.org,2002:str" else self.node.value

    def num(self, gt: float | None = None, ge: float | None = None) -> float:
        v = self.scalar()
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(f"must be a number, got {self.node.value!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.fail("must be finite")
        if gt is not None and not v > gt:
            raise self.fail(f"must be > {gt:g}")
        if ge is not None and not v >= ge:
            raise self.fail(f"must be >= {ge:g}")
        return v

    def int_(self) -> int:
        v = self.scalar()
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail("must be an integer")
        return int(v)

    def string(self) -> str:
        if not isinstance(self.node, yaml.ScalarNode):
            raise self.fail("must be a string")
        return str(self.node.value)

    def boolean(self) -> bool:
        v = self.scalar()
        if not isinstance(v, bool):
            raise self.fail("must be true or false")
        return v

    def vec2(self) -> tuple[float, float]:
        items = self.seq()
        if len(items) != 2:
            raise self.fail("must be [x, y]")
        return (items[0].num(), items[1].num())

    def plain(self) -> Any:
        """The node as plain Python data (for free-form texture parameters)."""
        return yaml.safe_load(yaml.serialize(self.node))


def _texture_ref(n: _Node, known: set[str]) -> str:
    from replay import textures as tx

    name = n.string()
    if name not in known and not tx.is_builtin(name):
        raise n.fail(f"unknown texture {name!r} (define it under `textures:` or use one of {', '.join(tx.builtin_names()[:8])}, ...)")
    return name


def _load_textures(n: _Node | None, base: Path) -> dict[str, dict[str, Any]]:
    from replay import textures as tx

    if n is None:
        return {}
    out: dict[str, dict[str, Any]] = {}
    for name, spec_node in n.free_mapping().items():
        spec = spec_node.plain()
        if not isinstance(spec, dict):
            raise spec_node.fail("must be a mapping with `kind`")
        try:
            spec = tx.validate_spec(spec, base)
        except ValueError as e:
            raise spec_node.fail(str(e)) from None
        out[name] = spec
    return out


def _load_walls(n: _Node, tex: set[str]) -> list[Wall]:
    walls: list[Wall] = []
    keys = ("thickness", "height", "texture", "texture_left", "texture_right", "texture_caps")
    for w in n.seq(min_len=1):
        m = w.mapping(optional=("from", "to", "polygon", "closed", *keys))
        if "thickness" not in m or "height" not in m or "texture" not in m:
            missing = [k for k in ("thickness", "height", "texture") if k not in m]
            raise w.fail(f"missing required field {missing[0]!r}")
        t = m["thickness"].num(gt=0)
        h = m["height"].num(gt=0)
        texture = _texture_ref(m["texture"], tex)
        faces = {k: (_texture_ref(m[k], tex) if k in m else None) for k in ("texture_left", "texture_right", "texture_caps")}
        if "polygon" in m:
            if "from" in m or "to" in m:
                raise m["polygon"].fail("give either from/to or polygon, not both")
            pts_nodes = m["polygon"].seq(min_len=2)
            pts = [p.vec2() for p in pts_nodes]
            closed = m["closed"].boolean() if "closed" in m else True
            segs = list(zip(pts[:-1], pts[1:], strict=True))
            seg_nodes = pts_nodes[1:]
            if closed and len(pts) > 2:
                segs.append((pts[-1], pts[0]))
                seg_nodes.append(pts_nodes[0])
            for (a, b), sn in zip(segs, seg_nodes, strict=True):
                if math.dist(a, b) <= 0:
                    raise sn.fail("zero-length wall segment (repeated point)")
                walls.append(Wall(a, b, t, h, texture, **faces))
        else:
            if "from" not in m or "to" not in m:
                raise w.fail("a wall needs `from` and `to`, or `polygon`")
            a, b = m["from"].vec2(), m["to"].vec2()
            if math.dist(a, b) <= 0:
                raise m["to"].fail("wall has zero length (from == to)")
            walls.append(Wall(a, b, t, h, texture, **faces))
    return walls


def _load_objects(n: _Node | None) -> list[WorldObject]:
    if n is None:
        return []
    out: list[WorldObject] = []
    seen: set[str] = set()
    for i, o in enumerate(n.seq()):
        m = o.mapping(required=("kind", "colour", "size"), optional=("x", "y", "theta", "pose", "hollow", "id"))
        kind = m["kind"].string()
        if kind not in OBJECT_KINDS:
            raise m["kind"].fail(f"unknown kind {kind!r} (one of {', '.join(OBJECT_KINDS)})")
        colour = m["colour"].string()
        colour = _COLOUR_ALIASES.get(colour, colour)
        if colour not in COLOURS:
            raise m["colour"].fail(f"unknown colour {colour!r} (one of {', '.join(COLOURS)})")
        oid = m["id"].string() if "id" in m else f"{colour}_{kind}_{i}"
        if oid in seen:
            raise (m["id"] if "id" in m else o).fail(f"duplicate object id {oid!r}")
        seen.add(oid)
        hollow = m["hollow"].boolean() if "hollow" in m else kind == "hollow_cube"
        if "pose" in m:  # pose: {x, y, theta} instead of flat x, y, theta
            for k in ("x", "y", "theta"):
                if k in m:
                    raise m[k].fail("give either pose or x/y/theta, not both")
            pm = m["pose"].mapping(required=("x", "y"), optional=("theta",))
        else:
            if "x" not in m or "y" not in m:
                raise o.fail(f"missing required field {'x' if 'x' not in m else 'y'!r} (or pose)")
            pm = m
        out.append(WorldObject(oid, kind, colour, m["size"].num(gt=0), pm["x"].num(), pm["y"].num(),
                               pm["theta"].num() if "theta" in pm else 0.0, hollow))
    return out


def _load_posters(n: _Node | None, tex: set[str]) -> list[Poster]:
    if n is None:
        return []
    out = []
    for p in n.seq():
        m = p.mapping(required=("x", "y", "theta", "width", "height", "texture"), optional=("z",))
        out.append(Poster(m["x"].num(), m["y"].num(), m["theta"].num(), m["width"].num(gt=0),
                          m["height"].num(gt=0), m["z"].num(ge=0) if "z" in m else 0.3,
                          _texture_ref(m["texture"], tex)))
    return out


def _load_lights(n: _Node | None) -> Lights:
    if n is None:
        return Lights()
    m = n.mapping(optional=("ambient", "points"))
    ambient = m["ambient"].num(ge=0) if "ambient" in m else 0.5
    pts = []
    if "points" in m:
        for p in m["points"].seq():
            q = p.mapping(required=("x", "y", "z", "intensity"), optional=("falloff",))
            pts.append(PointLight(q["x"].num(), q["y"].num(), q["z"].num(), q["intensity"].num(ge=0),
                                  q["falloff"].num(gt=0) if "falloff" in q else 3.0))
    return Lights(ambient, tuple(pts))


def _inside_bounds(n: _Node, x: float, y: float, b: tuple[float, float, float, float]) -> None:
    if not (b[0] <= x <= b[2] and b[1] <= y <= b[3]):
        raise n.fail(f"({x:g}, {y:g}) lies outside bounds {list(b)}")


def resolve_world_path(name_or_path: str | Path) -> Path:
    """A shipped world's name (services/replay/worlds/<name>.yaml) or a path to a file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists() or "/" in str(name_or_path):
        if not p.exists():
            raise FileNotFoundError(f"world file {p} does not exist")
        return p
    cand = WORLDS_DIR / f"{name_or_path}.yaml"
    if not cand.exists():
        shipped = sorted(q.stem for q in WORLDS_DIR.glob("*.yaml"))
        raise FileNotFoundError(f"no shipped world {name_or_path!r}; shipped: {shipped}")
    return cand


def shipped_worlds() -> list[str]:
    return sorted(q.stem for q in WORLDS_DIR.glob("*.yaml"))


def load_world(name_or_path: str | Path) -> World:
    """Load and validate a world by shipped name or path; raises WorldError naming line and field."""
    path = resolve_world_path(name_or_path)
    return parse_world(path.read_text(), path.name, base=path.parent, path=path)


def parse_world(text: str, fname: str = "<world>", base: Path | None = None, path: Path | None = None) -> World:
    """Parse world YAML text; `base` is the folder relative paths (texture images) refer to."""
    base = base if base is not None else Path.cwd()
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as e:
        line = e.problem_mark.line + 1 if e.problem_mark else 0
        raise WorldError(f"{fname}:{line}: (syntax): {e.problem}") from None
    if root is None:
        raise WorldError(f"{fname}:1: (top level): empty world file")
    top = _Node(root, "", fname)
    m = top.mapping(required=("bounds", "walls", "robot", "goals"),
                    optional=("name", "notes", "textures", "floor", "lights", "posters", "objects", "waypoints"))
    bn = m["bounds"]
    bl = bn.seq()
    if len(bl) != 4:
        raise bn.fail("must be [xmin, ymin, xmax, ymax]")
    bounds = tuple(x.num() for x in bl)
    if not (bounds[2] > bounds[0] and bounds[3] > bounds[1]):
        raise bn.fail("needs xmax > xmin and ymax > ymin")
    textures = _load_textures(m.get("textures"), base)
    tex_names = set(textures)
    floor_tex = "floor_yellow"
    if "floor" in m:
        fm = m["floor"].mapping(optional=("texture",))
        if "texture" in fm:
            floor_tex = _texture_ref(fm["texture"], tex_names)
    walls = _load_walls(m["walls"], tex_names)
    objects = _load_objects(m.get("objects"))
    for o, on in zip(objects, m["objects"].seq() if "objects" in m else [], strict=True):
        _inside_bounds(on, o.x, o.y, bounds)
    posters = _load_posters(m.get("posters"), tex_names)
    lights = _load_lights(m.get("lights"))
    rm = m["robot"].mapping(required=("start",))
    sm = rm["start"].mapping(required=("x", "y"), optional=("theta",))
    start = (sm["x"].num(), sm["y"].num(), sm["theta"].num() if "theta" in sm else 0.0)
    _inside_bounds(rm["start"], start[0], start[1], bounds)
    goals: dict[str, tuple[float, float, float | None]] = {}
    gm = m["goals"].free_mapping()
    if not gm:
        raise m["goals"].fail("needs at least one goal")
    for gname, gn in gm.items():
        g = gn.mapping(required=("x", "y"), optional=("theta",))
        goals[gname] = (g["x"].num(), g["y"].num(), g["theta"].num() if "theta" in g else None)
        _inside_bounds(gn, goals[gname][0], goals[gname][1], bounds)
    waypoints: dict[str, list[tuple[float, float, float]]] = {}
    if "waypoints" in m:
        for pname, pn in m["waypoints"].free_mapping().items():
            pts = []
            for wn in pn.seq(min_len=1):
                xs = wn.seq()
                if len(xs) != 3:
                    raise wn.fail("must be [x, y, theta]")
                pts.append((xs[0].num(), xs[1].num(), xs[2].num()))
                _inside_bounds(wn, pts[-1][0], pts[-1][1], bounds)
            waypoints[pname] = pts
    name = m["name"].string() if "name" in m else Path(fname).stem
    notes = m["notes"].string() if "notes" in m else ""
    return World(name, path, bounds, walls, objects, posters, start, goals, floor_tex, lights, textures, notes,
                 waypoints)
