"""The command line: bad input gets one clear line and a non-zero exit, and the shock tube writes its report."""
import json
import subprocess
import sys
import textwrap

import pytest

from tisph.scene import SCENES_DIR

SCENES = str(SCENES_DIR)


def tisph(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tisph", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def _one_clear_line(res, *words):
    assert res.returncode != 0
    assert "Traceback" not in res.stderr
    err = res.stderr.strip().splitlines()[-1].lower()
    for w in words:
        assert w.lower() in err, res.stderr


@pytest.mark.parametrize("args,words", [
    ([SCENES + "/shock_tube.py", "--set", "bogus=1"], ["unknown key 'bogus'"]),
    ([SCENES + "/shock_tube.py", "--set", "layout=diagonal", "--quiet"], ["unknown layout 'diagonal'"]),
    ([SCENES + "/shock_tube.py", "--set", "kernel=gauss", "--quiet"], ["unknown kernel 'gauss'"]),
    ([SCENES + "/shock_tube.py", "--method", "sph"], ["invalid choice: 'sph'"]),
    ([SCENES + "/shock_tube.py", "--arch", "metal"], ["invalid choice: 'metal'"]),
    ([SCENES + "/shock_tube.py", "--arch", "cuda", "--quiet"], ["backend 'cuda' is not available"]),
    ([SCENES + "/shock_tube.py", "--backend", "cuda", "--quiet"], ["backend 'cuda' is not available"]),
    ([SCENES + "/shock_tube.py", "--fp", "f16"], ["unknown precision"]),
    ([SCENES + "/shock_tube.py", "--renderer", "povray"], ["unknown renderer 'povray'"]),
    ([SCENES + "/nowhere.py"], ["not found"]),
])
def test_bad_input_is_one_clear_line(args, words):
    # Given a wrong key, name, backend or path, Then the CLI exits non-zero with one line naming it
    _one_clear_line(tisph(*args), *words)


def test_non_physical_initial_state(tmp_path):
    # Given a scene whose initial pressure is negative somewhere, Then it is refused before running
    scene = tmp_path / "bad.py"
    scene.write_text(textwrap.dedent('''
        """A tube with a negative pressure."""
        import numpy as np
        from tisph.config import SimConfig
        from tisph.scene import InitialState
        CONFIG = SimConfig(dim=1, box_lo=(0.0,), box_hi=(1.0,), walls=(True,), n=20)
        def initial_state(cfg):
            x = (np.arange(20) + 0.5) / 20
            p = np.where(x < 0.5, 1.0, -0.1)
            return InitialState(x=x[:, None], v=np.zeros((20, 1)), m=np.full(20, 0.05), rho=np.ones(20), p=p)
        '''))
    res = tisph(str(scene), "--quiet", "--out", str(tmp_path / "out"))
    _one_clear_line(res, "non-physical initial state", "has p = -0.1")


def test_list_shows_every_scene():
    res = tisph("--list")
    assert res.returncode == 0
    assert "shock_tube.py" in res.stdout and "implosion.py" in res.stdout
    assert "Monaghan & Gingold" in res.stdout


def test_shock_tube_report(tmp_path):
    # Given a small tube run through the CLI with the scene's methods, Then the figures and metric tables exist and
    # the metrics are those of the exact-solution comparison (finite, one row per method)
    res = tisph(SCENES + "/shock_tube.py", "--n", "300", "--t-end", "0.1", "--quiet", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    for name in ("density.png", "pressure.png", "velocity.png", "metrics.csv", "metrics.json"):
        assert (tmp_path / name).stat().st_size > 0
    rows = json.loads((tmp_path / "metrics.json").read_text())
    assert [r["method"] for r in rows] == ["classic", "riemann", "riemann-muscl"]  # CONFIG.methods, in order
    for r in rows:
        assert 0 < r["L1_rho"] < 0.05 and r["pair_interactions_per_s"] > 0
        meta = json.loads((tmp_path / r["method"] / "meta.json").read_text())
        assert meta["backend"]["arch"] == "cpu" and meta["backend"]["fp"] == "f64"
        assert meta["config"]["n"] == 300 and meta["steps"] > 0
