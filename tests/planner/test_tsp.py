"""TSP: exact DP against brute force; LKH and the GA on the same instances; TSPLIB files and distances."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from planner import tsp, tsplib

# Published TSPLIB instances (coordinates from TSPLIB's burma14.tsp and ulysses16.tsp) with their optima.
BURMA14 = """NAME: burma14
TYPE: TSP
COMMENT: 14-Staedte in Burma (Zaw Win)
DIMENSION: 14
EDGE_WEIGHT_TYPE: GEO
DISPLAY_DATA_TYPE: COORD_DISPLAY
NODE_COORD_SECTION
   1  16.47       96.10
   2  16.47       94.44
   3  20.09       92.54
   4  22.39       93.37
   5  25.23       97.24
   6  22.00       96.05
   7  20.47       97.02
   8  17.20       96.29
   9  16.30       97.38
  10  14.05       98.12
  11  16.53       97.38
  12  21.52       95.59
  13  19.41       97.13
  14  20.09       94.55
EOF
"""
ULYSSES16 = """NAME: ulysses16.tsp
TYPE: TSP
COMMENT: Odyssey of Ulysses (Groetschel/Padberg)
DIMENSION: 16
EDGE_WEIGHT_TYPE: GEO
DISPLAY_DATA_TYPE: COORD_DISPLAY
NODE_COORD_SECTION
 1 38.24 20.42
 2 39.57 26.15
 3 40.56 25.32
 4 36.26 23.12
 5 33.48 10.54
 6 37.56 12.19
 7 38.42 13.11
 8 37.52 20.44
 9 41.23 9.10
 10 41.17 13.05
 11 36.08 -5.21
 12 38.47 15.13
 13 38.15 15.35
 14 37.51 15.17
 15 35.49 14.32
 16 39.36 19.56
EOF
"""


def brute_force(D, closed=True):
    n = len(D)
    best = math.inf
    for perm in itertools.permutations(range(1, n)):
        best = min(best, tsp.tour_length(D, (0, *perm), closed))
    return best


@pytest.mark.parametrize("n", [3, 5, 7, 8])
@pytest.mark.parametrize("closed", [True, False])
def test_exact_equals_brute_force(n, closed):
    rng = np.random.default_rng(n + 10 * closed)
    for _ in range(3):
        D = np.round(rng.uniform(1, 100, (n, n)))
        D = np.triu(D, 1) + np.triu(D, 1).T
        r = tsp.solve_exact(D, 0, closed)
        assert r.order[0] == 0 and sorted(r.order) == list(range(n))
        assert r.length == pytest.approx(brute_force(D, closed))
        assert r.length == pytest.approx(tsp.tour_length(D, r.order, closed))


def test_exact_is_right_on_asymmetric_matrices_and_other_starts():
    rng = np.random.default_rng(5)
    D = np.round(rng.uniform(1, 50, (7, 7)))
    np.fill_diagonal(D, 0)
    r = tsp.solve_exact(D, 3)
    assert r.order[0] == 3
    best = min(tsp.tour_length(D, (3, *p)) for p in itertools.permutations([0, 1, 2, 4, 5, 6]))
    assert r.length == pytest.approx(best)


def test_lkh_and_ga_find_the_optimum_of_small_instances():
    rng = np.random.default_rng(1)
    pts = rng.uniform(0, 100, (11, 2))
    D = tsplib.coord_distances("EUC_2D", pts).astype(float)
    best = tsp.solve_exact(D, 0).length
    lkh = tsp.solve_lkh(D, 0)
    assert lkh.length == pytest.approx(best) and sorted(lkh.order) == list(range(11)) and lkh.order[0] == 0
    open_best = tsp.solve_exact(D, 0, closed=False).length
    lkh_open = tsp.solve_lkh(D, 0, closed=False)
    assert lkh_open.order[0] == 0 and lkh_open.length == pytest.approx(open_best)
    ga = tsp.solve_ga(D, 0, config=tsp.GaConfig(generations=300), rng=np.random.default_rng(0))
    assert sorted(ga.order) == list(range(11)) and ga.length >= best - 1e-9


@pytest.mark.parametrize(("text", "optimum"), [(BURMA14, 3323), (ULYSSES16, 6859)])
def test_geo_instances_give_the_published_optima(text, optimum):
    p = tsplib.parse(text)
    assert p.dimension == len(p.ids)
    assert tsp.solve_exact(p.distances.astype(float), 0).length == optimum
    assert tsp.solve_lkh(p.distances.astype(float), 0).length == optimum


def test_distance_functions_by_tsplib_rules():
    xy = np.array([[0.0, 0.0], [3.0, 4.0], [1.0, 1.0], [10.0, 0.0]])
    assert tsplib.coord_distances("EUC_2D", xy)[0].tolist() == [0, 5, 1, 10]  # nint(1.414) = 1
    assert tsplib.coord_distances("CEIL_2D", xy)[0].tolist() == [0, 5, 2, 10]
    # ATT: r = sqrt(d^2 / 10); 5 -> 1.581 -> nint 2 (>= r) -> 2; 1.414 -> 0.447 -> 0 < r -> 1; 10 -> 3.162 -> 3 < r -> 4
    assert tsplib.coord_distances("ATT", xy)[0].tolist() == [0, 2, 1, 4]
    # nint rounds half up: 2.5 -> 3
    assert tsplib.coord_distances("EUC_2D", np.array([[0.0, 0.0], [2.5, 0.0]]))[0, 1] == 3


@pytest.mark.parametrize(("fmt", "weights"), [
    ("FULL_MATRIX", "0 1 2\n1 0 3\n2 3 0"),
    ("UPPER_ROW", "1 2\n3"),
    ("LOWER_ROW", "1\n2 3"),
    ("UPPER_DIAG_ROW", "0 1 2\n0 3\n0"),
    ("LOWER_DIAG_ROW", "0\n1 0\n2 3 0"),
    ("UPPER_COL", "1\n2 3"),
    ("LOWER_COL", "1 2\n3"),
    ("UPPER_DIAG_COL", "0\n1 0\n2 3 0"),
    ("LOWER_DIAG_COL", "0 1 2\n0 3\n0"),
])
def test_explicit_formats(fmt, weights):
    text = ("NAME : t\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
            f"EDGE_WEIGHT_FORMAT : {fmt}\nEDGE_WEIGHT_SECTION\n{weights}\nEOF\n")
    assert tsplib.parse(text).distances.tolist() == [[0, 1, 2], [1, 0, 3], [2, 3, 0]]


def test_bad_files_name_the_problem():
    with pytest.raises(tsplib.TsplibError, match="FOO.*not a TSPLIB95 keyword"):
        tsplib.parse("NAME: x\nFOO: 3\nDIMENSION: 2\n")
    with pytest.raises(tsplib.TsplibError, match="node id 2 appears twice"):
        tsplib.parse("DIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n2 3 3\nEOF\n")
    with pytest.raises(tsplib.TsplibError, match="DIMENSION says 3"):
        tsplib.parse("DIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 1\nEOF\n")
    with pytest.raises(tsplib.TsplibError, match="not supported"):
        tsplib.parse("DIMENSION: 2\nEDGE_WEIGHT_TYPE: MAN_3D\n")
    with pytest.raises(tsplib.TsplibError, match="needs 3"):
        tsplib.parse("DIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: UPPER_ROW\nEDGE_WEIGHT_SECTION\n1 2\n")
    with pytest.raises(tsp.TspError):
        tsp.solve_exact(np.array([[0, 1], [1, np.nan]]))


def test_robotctl_tsp_solve_prints_the_tour_from_node_1_and_the_length(tmp_path, capsys):
    from robotctl.__main__ import main

    f = tmp_path / "burma14.tsp"
    f.write_text(BURMA14)
    assert main(["tsp", "solve", str(f)]) == 0
    lines = capsys.readouterr().out.split()
    assert lines[-2:] == ["length:", "3323"]
    tour = [int(v) for v in lines[:-2]]
    assert tour[0] == 1 and sorted(tour) == list(range(1, 15))
    bad = tmp_path / "bad.tsp"
    bad.write_text("NAME: x\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EUC_2D\nBOGUS: 1\n")
    assert main(["tsp", "solve", str(bad)]) == 2
    assert "BOGUS" in capsys.readouterr().err
