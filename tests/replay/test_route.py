"""Shortest disc routes on constructed worlds against closed-form lengths, and on the shipped worlds."""

import math
import textwrap

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from replay.route import NoRoute, StartOccupied, inflate_convex, robot_route_radius, shortest_route
from replay.world import load_world, parse_world

R = 0.2126  # footprint radius + clearance, about the robot's


def world(walls: str, start=(0.5, 0.5), goal=(3.5, 0.5), bounds="[-1, -1, 10, 10]") -> object:
    text = (f"bounds: {bounds}\nwalls:\n" + textwrap.indent(textwrap.dedent(walls), "  ")
            + f"robot: {{start: {{x: {start[0]}, y: {start[1]}}}}}\n"
            + f"goals: {{goal: {{x: {goal[0]}, y: {goal[1]}}}}}\n")
    return parse_world(text, "t.yaml")


def seg_poly_distance(p, q, poly):
    """Smallest distance between segment p-q and polygon edges (no containment test needed here)."""
    best = np.inf
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        for s in np.linspace(0, 1, 41):
            x = p + s * (q - p)
            t = np.clip(np.dot(x - a, b - a) / np.dot(b - a, b - a), 0, 1)
            best = min(best, np.linalg.norm(x - (a + t * (b - a))))
    return best


def test_straight_corridor():
    w = world("""\
        - {from: [0, 0], to: [6, 0], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [0, 1.2], to: [6, 1.2], thickness: 0.1, height: 1, texture: paint_white}
        """, start=(0.5, 0.6), goal=(5.2, 0.6))
    L, poly = shortest_route(w, R)
    assert L == pytest.approx(4.7, abs=1e-9)
    assert len(poly) == 2


def test_corridor_too_narrow_has_no_route():
    w = world("""\
        - {from: [0, 0], to: [6, 0], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [0, 0.45], to: [6, 0.45], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [0, 0], to: [0, 0.45], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [6, 0], to: [6, 0.45], thickness: 0.1, height: 1, texture: paint_white}
        """, start=(0.5, 0.225), goal=(5.0, 0.225))
    with pytest.raises(StartOccupied):
        shortest_route(w, R)
    with pytest.raises(NoRoute):
        shortest_route(w, 0.1, start=(0.5, 0.225), goal=(8.0, 0.225))  # goal outside the closed box


def l_world():
    # corridor 1 along +x (inner faces y = 0 .. 1.6), corridor 2 along +y (x = 5 .. 6.6); inner corner (5, 1.6)
    return world("""\
        - {from: [-0.05, -0.05], to: [6.65, -0.05], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [-0.05, 1.65], to: [4.95, 1.65], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [4.95, 1.65], to: [4.95, 7.05], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [6.65, -0.05], to: [6.65, 7.05], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [-0.05, -0.05], to: [-0.05, 1.65], thickness: 0.1, height: 1, texture: paint_white}
        - {from: [4.95, 7.05], to: [6.65, 7.05], thickness: 0.1, height: 1, texture: paint_white}
        """, start=(0.8, 0.8), goal=(5.8, 6.2))


def l_closed_form(S, G, c, r):
    """Disc route around one convex corner c: two tangents plus the arc between them."""
    S, G, c = map(np.asarray, (S, G, c))
    dS, dG = np.linalg.norm(S - c), np.linalg.norm(G - c)
    ang = math.acos(np.dot(S - c, G - c) / (dS * dG))  # angle S-c-G on the free side (< pi here)
    turn = math.pi - ang
    arc = turn + math.asin(r / dS) + math.asin(r / dG)
    return math.sqrt(dS**2 - r**2) + math.sqrt(dG**2 - r**2) + r * arc


def test_l_corridor_matches_closed_form_and_keeps_clearance():
    w = l_world()
    L, poly = shortest_route(w, R)
    exact = l_closed_form((0.8, 0.8), (5.8, 6.2), (5.0, 1.6), R)
    assert L == pytest.approx(exact, abs=1e-3)
    lo, _ = shortest_route(w, R, inscribed=True)
    assert lo <= L + 1e-9 and L - lo < 1e-3
    assert lo == pytest.approx(exact, abs=1e-3)
    # every leg keeps the full radius from every wall
    for p, q in zip(poly[:-1], poly[1:], strict=True):
        for wp in w.wall_polygons():
            assert seg_poly_distance(p, q, wp) >= R - 1e-6


def test_inflation_is_conservative():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    out = inflate_convex(sq, 0.2, 72)
    centre = np.array([0.5, 0.5])
    # every vertex is at least r from the square, at most r / cos(pi / 72)
    d = np.array([np.linalg.norm(np.maximum(np.abs(v - centre) - 0.5, 0)) for v in out])
    assert d.min() >= 0.2 - 1e-12 and d.max() <= 0.2 / math.cos(math.pi / 72) + 1e-12


@pytest.mark.parametrize(("name", "paper_length"), [("paper_env1", 9.23), ("paper_env2", 12.8)])
def test_paper_worlds_have_the_papers_minimal_length(name, paper_length, robot):
    w = load_world(name)
    L, _ = shortest_route(w, robot_route_radius(robot))
    assert L == pytest.approx(paper_length, abs=0.01)


@pytest.fixture(scope="module")
def robot():
    from runtime.robot import load_robot

    return load_robot()


@settings(max_examples=30, deadline=None)
@given(cx=st.floats(2.0, 4.0), cy=st.floats(2.0, 4.0), length=st.floats(0.3, 3.0), ang=st.floats(0, math.pi),
       sx=st.floats(0.3, 5.7), sy=st.floats(0.3, 1.0), gx=st.floats(0.3, 5.7), gy=st.floats(5.0, 5.7))
def test_random_wall_route_is_feasible_and_bounded(cx, cy, length, ang, sx, sy, gx, gy):
    dx, dy = 0.5 * length * math.cos(ang), 0.5 * length * math.sin(ang)
    w = world(f"- {{from: [{cx - dx}, {cy - dy}], to: [{cx + dx}, {cy + dy}], thickness: 0.1, height: 1, texture: paint_white}}\n",
              start=(sx, sy), goal=(gx, gy), bounds="[-2, -2, 8, 8]")
    wall = w.wall_polygons()[0]
    for px, py in ((sx, sy), (gx, gy)):  # start and goal must be free (else StartOccupied / GoalOccupied)
        pt = np.array([px, py])
        assume(seg_poly_distance(pt, pt, wall) > R + 1e-3)
    L, poly = shortest_route(w, R)
    lo, _ = shortest_route(w, R, inscribed=True)
    straight = math.hypot(gx - sx, gy - sy)
    assert straight - 1e-9 <= lo <= L + 1e-9
    assert L - lo < 2e-3
    assert L == pytest.approx(float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1))), abs=1e-9)
    assert np.allclose(poly[0], (sx, sy)) and np.allclose(poly[-1], (gx, gy))
    for p, q in zip(poly[:-1], poly[1:], strict=True):
        assert seg_poly_distance(p, q, w.wall_polygons()[0]) >= R - 1e-6
