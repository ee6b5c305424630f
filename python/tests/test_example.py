"""examples/python/decide_pair.py: the quick start from Python gives the command's decision and picture."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

import depthavoid as da

from support import CONFIG_DIR, SOURCE_DIR, assert_vector, cli_pair_args, close, run_cli

SCRIPT = SOURCE_DIR / "examples" / "python" / "decide_pair.py"


def run_script(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.cli
def test_quick_start_equals_command(cli, motorcycle, tmp_path):
    proc = run_script("--out", tmp_path / "py")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 1
    mine = json.loads(lines[0])
    assert "picture: " in proc.stderr
    # The quick start's own command: the bundled pair with examples/config/motorcycle.yaml.
    j = run_cli(cli, cli_pair_args(motorcycle["left"], motorcycle["right"], motorcycle["calib"],
                                   str(CONFIG_DIR / "motorcycle.yaml"), out=tmp_path / "cli"))
    assert set(mine) == set(j)
    assert set(mine["timings_us"]) == set(j["timings_us"])
    for key in set(j) - {"timings_us"}:
        if isinstance(j[key], list):
            assert_vector(j[key], mine[key], key)
        elif isinstance(j[key], float):
            assert close(j[key], mine[key]), key
        else:
            assert mine[key] == j[key], key
    # decision.json holds the printed decision.
    assert json.loads((tmp_path / "py" / "decision.json").read_text()) == mine
    # The chain picture equals the command's but for the text line with the time (the bottom rows).
    a = cv2.imread(str(tmp_path / "py" / "chain.png"))
    b = cv2.imread(str(tmp_path / "cli" / "chain.png"))
    assert a is not None and b is not None and a.shape == b.shape
    top = int(0.9 * a.shape[0])
    np.testing.assert_array_equal(a[:top], b[:top])
    assert (a != b).any(axis=2).mean() < 0.01
    for name in ["depth_raw.pfm", "depth_filtered.pfm"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name


def test_quick_start_errors_are_clear(tmp_path):
    missing = tmp_path / "missing.png"
    proc = run_script("--left", missing, "--out", tmp_path / "out")
    assert proc.returncode == 2
    with pytest.raises(da.Error) as error:  # the library's message for the same mistake
        da.read_image(str(missing))
    assert proc.stderr.strip() == f"decide_pair.py: error: {error.value}"
    assert not (tmp_path / "out").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text("corridor:\n  decision_distance_m: -3\n")
    proc = run_script("--config", bad, "--out", tmp_path / "out")
    assert proc.returncode == 2
    with pytest.raises(da.Error) as error:
        da.read_config(str(bad))
    assert proc.stderr.strip() == f"decide_pair.py: error: {error.value}"
