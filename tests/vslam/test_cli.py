"""`robotctl vslam run --tum DIR`: the contract's flags and outputs on a TUM folder the simulator wrote."""

from __future__ import annotations

import json

import numpy as np
import pytest
import vslam_helpers as H  # noqa: I001

from replay.tum import write_tum
from robotctl.__main__ import main

pytestmark = pytest.mark.slow


def test_vslam_run_on_a_tum_folder_writes_the_estimate_with_rgb_stamps(tmp_path, capsys):
    seq = H.corridor()
    n = 25
    t0 = 1305031102.175304  # stamps of a real recording's size: 16 significant digits
    frames = [(t0 + i / H.RATE, seq.rgb[i], seq.depth[i], seq.T_world_camera[i]) for i in range(n)]
    write_tum(tmp_path / "seq", frames)
    # TUM's own layout: depth stamps a few ms off the colour ones
    dep = (tmp_path / "seq" / "depth.txt").read_text().splitlines()
    shifted = [line if line.startswith("#") else f"{float(line.split()[0]) + 0.004:.6f} {line.split()[1]}" for line in dep]
    (tmp_path / "seq" / "depth.txt").write_text("\n".join(shifted) + "\n")
    out = tmp_path / "est.txt"
    rc = main(["vslam", "run", "--tum", str(tmp_path / "seq"), "--fx", "262.5", "--fy", "262.5", "--cx", "159.5",
               "--cy", "119.5", "--depth-scale", "5000", "--out", str(out), "--quiet"])
    assert rc == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert last["frames"] == n and last["tracked_fraction"] == 1.0
    assert last["track_ms_median"] > 0 and last["ate_rmse_m"] < 0.03
    rows = [line.split() for line in out.read_text().splitlines() if not line.startswith("#")]
    rgb_stamps = [line.split()[0] for line in (tmp_path / "seq" / "rgb.txt").read_text().splitlines()
                  if not line.startswith("#")]
    assert [r[0] for r in rows] == rgb_stamps  # every line carries its rgb.txt stamp, verbatim
    q = np.array([[float(v) for v in r[4:8]] for r in rows])
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)


def test_vslam_run_refuses_a_folder_that_is_not_tum(tmp_path, capsys):
    assert main(["vslam", "run", "--tum", str(tmp_path)]) == 2
    assert "rgb.txt" in capsys.readouterr().err
