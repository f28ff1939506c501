"""Derive deploy/ir/GP2D120.csv from the Sharp GP2D120 data sheet (see README.md, "Source").

    python deploy/ir/derive_gp2d120.py > deploy/ir/GP2D120.csv

Over its rated range (4-30 cm) the sensor's triangulating PSD gives an output that follows
V(d) = a / (d + k) + b. The three constants are fixed by three typical values of the data sheet:
V(30 cm) = 0.40 V and the output change from 30 cm to 4 cm, 2.25 V (its electro-optical table), and
V(10 cm) = 1.30 V read off its typical curve ("analog output voltage vs distance to reflective
object", white reflector). Beyond 30 cm the same law continues to the table's end at 40 cm. Below the
peak (3 cm) the output rises from the sensor's dark level; those rows are read off the curve.
"""

from __future__ import annotations

V30, DV_30_4, V10 = 0.40, 2.25, 1.30  # V, typical, data sheet
RISING = [(0.0, 0.300), (0.5, 0.751), (1.0, 1.250), (1.5, 1.836), (2.0, 2.400), (2.5, 2.820), (3.0, 3.000)]
FALLING_CM = [3.5, *[x / 2 for x in range(8, 21)], *range(11, 21), 22.5, 25, 27.5, 30, 32.5, 35, 37.5, 40]


def law() -> tuple[float, float, float]:
    """(a, k, b) of V = a / (d + k) + b through V(4) = V30 + DV, V(10) = V10, V(30) = V30."""
    v4 = V30 + DV_30_4
    # (V4 - V10) / (V10 - V30) = [6 / ((4+k)(10+k))] / [20 / ((10+k)(30+k))] = 6 (30+k) / (20 (4+k))
    r = (v4 - V10) / (V10 - V30)
    k = (180.0 - 80.0 * r) / (20.0 * r - 6.0)
    a = (v4 - V10) * (4 + k) * (10 + k) / 6.0
    b = V30 - a / (30 + k)
    return a, k, b


def rows() -> list[tuple[float, float]]:
    a, k, b = law()
    return RISING + [(d, a / (d + k) + b) for d in FALLING_CM]


if __name__ == "__main__":
    print("distance_cm,voltage_v")
    for d, v in rows():
        print(f"{d:g},{v:.3f}")
