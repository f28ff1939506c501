"""TSPLIB95 files (Reinelt 1995): parse a .tsp file and compute its integer distances by TSPLIB's rules.

Keywords of the specification part: NAME, TYPE, COMMENT, DIMENSION, CAPACITY, EDGE_WEIGHT_TYPE,
EDGE_WEIGHT_FORMAT, EDGE_DATA_FORMAT, NODE_COORD_TYPE, DISPLAY_DATA_TYPE, EOF; data sections
NODE_COORD_SECTION, DEPOT_SECTION, DEMAND_SECTION, EDGE_DATA_SECTION, FIXED_EDGES_SECTION,
DISPLAY_DATA_SECTION, TOUR_SECTION, EDGE_WEIGHT_SECTION. Anything else is an error naming the line.

Distance functions (integers, as TSPLIB defines them; nint(x) = (int)(x + 0.5)):
- EUC_2D: nint(sqrt(xd^2 + yd^2)); CEIL_2D: ceil(sqrt(xd^2 + yd^2));
- ATT (pseudo-Euclidean): r = sqrt((xd^2 + yd^2) / 10), t = nint(r), d = t + 1 if t < r else t;
- GEO: coordinates DDD.MM (degrees, minutes); as in TSPLIB's FAQ (the version that gives the
  published optima): deg = (int) x, min = x - deg, rad = PI * (deg + 5 * min / 3) / 180 with
  PI = 3.141592; RRR = 6378.388; q1 = cos(lon_i - lon_j), q2 = cos(lat_i - lat_j),
  q3 = cos(lat_i + lat_j); d = (int)(RRR * acos(0.5 * ((1 + q1) q2 - (1 - q1) q3)) + 1);
- EXPLICIT: EDGE_WEIGHT_SECTION in FULL_MATRIX, UPPER_ROW, LOWER_ROW, UPPER_DIAG_ROW, LOWER_DIAG_ROW,
  UPPER_COL, LOWER_COL, UPPER_DIAG_COL or LOWER_DIAG_COL.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KEYWORDS = {"NAME", "TYPE", "COMMENT", "DIMENSION", "CAPACITY", "EDGE_WEIGHT_TYPE", "EDGE_WEIGHT_FORMAT",
            "EDGE_DATA_FORMAT", "NODE_COORD_TYPE", "DISPLAY_DATA_TYPE", "EOF"}
SECTIONS = {"NODE_COORD_SECTION", "DEPOT_SECTION", "DEMAND_SECTION", "EDGE_DATA_SECTION", "FIXED_EDGES_SECTION",
            "DISPLAY_DATA_SECTION", "TOUR_SECTION", "EDGE_WEIGHT_SECTION"}
SUPPORTED_TYPES = {"EUC_2D", "CEIL_2D", "ATT", "GEO", "EXPLICIT"}
FORMATS = {"FULL_MATRIX", "UPPER_ROW", "LOWER_ROW", "UPPER_DIAG_ROW", "LOWER_DIAG_ROW", "UPPER_COL", "LOWER_COL",
           "UPPER_DIAG_COL", "LOWER_DIAG_COL"}


class TsplibError(ValueError):
    """A file that is not valid TSPLIB95 (or uses what this reader does not support); names the line."""


@dataclass(frozen=True)
class TsplibProblem:
    name: str
    dimension: int
    edge_weight_type: str
    ids: list[int]  # the file's node ids, in file order (1..N for EXPLICIT)
    distances: np.ndarray  # (N, N) int64


def _nint(x: np.ndarray) -> np.ndarray:
    return np.floor(x + 0.5).astype(np.int64)


def _geo_rad(x: np.ndarray) -> np.ndarray:
    deg = np.trunc(x)
    mn = x - deg
    return 3.141592 * (deg + 5.0 * mn / 3.0) / 180.0


def coord_distances(kind: str, xy: np.ndarray) -> np.ndarray:
    """TSPLIB integer distances (N, N) for node coordinates (N, 2) and an EDGE_WEIGHT_TYPE."""
    x, y = xy[:, 0], xy[:, 1]
    if kind in ("EUC_2D", "CEIL_2D", "ATT"):
        xd = x[:, None] - x[None, :]
        yd = y[:, None] - y[None, :]
        if kind == "EUC_2D":
            D = _nint(np.sqrt(xd * xd + yd * yd))
        elif kind == "CEIL_2D":
            D = np.ceil(np.sqrt(xd * xd + yd * yd)).astype(np.int64)
        else:
            r = np.sqrt((xd * xd + yd * yd) / 10.0)
            t = _nint(r)
            D = np.where(t < r, t + 1, t)
    elif kind == "GEO":
        lat, lon = _geo_rad(x), _geo_rad(y)
        q1 = np.cos(lon[:, None] - lon[None, :])
        q2 = np.cos(lat[:, None] - lat[None, :])
        q3 = np.cos(lat[:, None] + lat[None, :])
        arg = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
        D = (6378.388 * np.arccos(arg) + 1.0).astype(np.int64)
    else:
        raise TsplibError(f"EDGE_WEIGHT_TYPE {kind} has no coordinate distance")
    np.fill_diagonal(D, 0)
    return D


def _explicit(fmt: str, n: int, w: list[float], where: str) -> np.ndarray:
    D = np.zeros((n, n))
    if fmt == "FULL_MATRIX":
        need = n * n
        cells = [(i, j) for i in range(n) for j in range(n)]
    else:
        diag = "DIAG" in fmt
        upper_row = fmt.startswith("UPPER") and fmt.endswith("ROW") or fmt.startswith("LOWER") and fmt.endswith("COL")
        cells = []
        for i in range(n):
            rng = range(i if diag else i + 1, n) if upper_row else range(0, i + 1 if diag else i)
            cells += [(i, j) for j in rng]
        if fmt.endswith("COL"):
            cells = [(j, i) for i, j in cells]  # column-wise listing of the same triangle, transposed
        need = len(cells)
    if len(w) != need:
        raise TsplibError(f"{where}: EDGE_WEIGHT_SECTION has {len(w)} numbers, {fmt} of dimension {n} needs {need}")
    for (i, j), v in zip(cells, w, strict=True):
        D[i, j] = v
        if fmt != "FULL_MATRIX":
            D[j, i] = v
    return D


def parse(text: str, fname: str = "<tsp>") -> TsplibProblem:
    """Parse TSPLIB95 text (TYPE TSP, or ATSP for EXPLICIT full matrices)."""
    spec: dict[str, str] = {}
    coords: dict[int, tuple[float, float]] = {}
    coord_order: list[int] = []
    weights: list[float] = []
    weights_line = 0
    section = None
    lines = text.splitlines()
    for ln, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        where = f"{fname}:{ln}"
        head = line.split(":", 1)[0].strip().upper() if ":" in line else line.split()[0].upper()
        if not _is_number(head):
            if head == "EOF":
                break
            if head in SECTIONS:
                section = head
                if head == "EDGE_WEIGHT_SECTION":
                    weights_line = ln
                continue
            if head not in KEYWORDS:
                raise TsplibError(f"{where}: {head!r} is not a TSPLIB95 keyword")
            if ":" not in line:
                raise TsplibError(f"{where}: {head} needs a value ('{head} : value')")
            if head in spec:
                raise TsplibError(f"{where}: {head} given twice")
            spec[head] = line.split(":", 1)[1].strip()
            section = None
            continue
        if section is None:
            raise TsplibError(f"{where}: data outside a section: {line!r}")
        parts = line.split()
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            raise TsplibError(f"{where}: {section} expects numbers, got {line!r}") from None
        if section == "NODE_COORD_SECTION":
            if len(nums) != 3 or nums[0] != int(nums[0]):
                raise TsplibError(f"{where}: a node line is 'id x y', got {line!r}")
            nid = int(nums[0])
            if nid in coords:
                raise TsplibError(f"{where}: node id {nid} appears twice")
            coords[nid] = (nums[1], nums[2])
            coord_order.append(nid)
        elif section == "EDGE_WEIGHT_SECTION":
            weights += nums
        # other sections (display data, depots, tours, ...) do not change the distances
    if "DIMENSION" not in spec:
        raise TsplibError(f"{fname}: DIMENSION is missing")
    try:
        n = int(spec["DIMENSION"])
    except ValueError:
        raise TsplibError(f"{fname}: DIMENSION must be an integer, got {spec['DIMENSION']!r}") from None
    if n < 1:
        raise TsplibError(f"{fname}: DIMENSION must be >= 1, got {n}")
    typ = spec.get("TYPE", "TSP").split()[0].upper()
    if typ not in ("TSP", "ATSP"):
        raise TsplibError(f"{fname}: TYPE {typ} is not a travelling salesman problem (TSP, ATSP)")
    kind = spec.get("EDGE_WEIGHT_TYPE", "").upper()
    if kind not in SUPPORTED_TYPES:
        raise TsplibError(f"{fname}: EDGE_WEIGHT_TYPE {kind or '(missing)'} is not supported "
                          f"({', '.join(sorted(SUPPORTED_TYPES))})")
    if kind == "EXPLICIT":
        fmt = spec.get("EDGE_WEIGHT_FORMAT", "").upper()
        if fmt not in FORMATS:
            raise TsplibError(f"{fname}: EDGE_WEIGHT_FORMAT {fmt or '(missing)'} is not one of {', '.join(sorted(FORMATS))}")
        if typ == "ATSP" and fmt != "FULL_MATRIX":
            raise TsplibError(f"{fname}: an ATSP needs EDGE_WEIGHT_FORMAT FULL_MATRIX")
        D = _explicit(fmt, n, weights, f"{fname}:{weights_line}")
        if np.any(D != np.round(D)):
            raise TsplibError(f"{fname}: explicit weights must be integers")
        ids = coord_order if len(coord_order) == n else list(range(1, n + 1))
        D = D.astype(np.int64)
    else:
        if len(coords) != n:
            raise TsplibError(f"{fname}: NODE_COORD_SECTION has {len(coords)} nodes, DIMENSION says {n}")
        ids = coord_order
        D = coord_distances(kind, np.array([coords[i] for i in ids], dtype=np.float64))
    return TsplibProblem(spec.get("NAME", ""), n, kind, ids, D)


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def load(path) -> TsplibProblem:
    from pathlib import Path

    p = Path(path)
    return parse(p.read_text(encoding="utf-8", errors="replace"), p.name)


