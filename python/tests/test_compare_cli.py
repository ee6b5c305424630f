"""(1) The Python result equals the C++ command's on every bundled pair and config.

Each case runs `depthavoid pair` (the reference) and the same chain through the Python API
(support.python_pair: read_config, read_image, load_calibration, check_rectified_pair,
StereoMatcher, with_matcher, ObstacleAvoider.process), then compares every field of the
decision JSON; the raw and the filtered depth images are compared pixel for pixel with the
command's PFM files.
"""

import subprocess

import numpy as np
import pytest

import depthavoid as da
from support import CONFIG_DIR, CONFIGS, DATA_DIR, assert_decision_matches, cli_pair_args, python_pair, run_cli

pytestmark = pytest.mark.cli


def config_path(name):
    return None if name is None else str(CONFIG_DIR / name)


@pytest.mark.parametrize("config", CONFIGS, ids=lambda c: c or "defaults")
@pytest.mark.parametrize("index", range(4), ids=["motorcycle", "cones", "aloe", "rubberwhale"])
def test_pair_equals_command(cli, pairs, index, config, tmp_path):
    pair = pairs[index]
    args = cli_pair_args(pair["left"], pair["right"], pair["calib"], config_path(config), out=tmp_path)
    j = run_cli(cli, args)
    mine = python_pair(pair["left"], pair["right"], pair["calib"], config_path(config))
    assert_decision_matches(j, mine["decision"])
    # The depth images the command wrote: the matcher's (raw) and the avoider's (filtered).
    raw = da.read_pfm(str(tmp_path / "depth_raw.pfm"))
    filtered = da.read_pfm(str(tmp_path / "depth_filtered.pfm"))
    np.testing.assert_array_equal(raw, mine["depth"].to_disparity())
    np.testing.assert_array_equal(filtered, mine["avoider"].filtered_depth().to_disparity())
    # Internal consistency of the Python side.
    d = mine["decision"]
    assert len(mine["avoider"].tested_corridors()) == d.counts.corridors_tested
    assert len(mine["avoider"].dark_cells()) == d.counts.dark_cells


@pytest.mark.parametrize("options", [
    {"velocity": (0.2, 0.0, 1.0)},
    {"velocity": (-0.3, 0.1, 0.8)},
    {"goal": (-0.16, -0.52, 3.0)},
    {"goal": (-0.16, -0.52, 3.0), "goal_distance": 2.8},
    {"goal": (0.3, -0.2, 1.0)},
    {"goal": (-1.0, 0.0, -1.0), "goal_distance": 2.0},
], ids=["velocity-right", "velocity-left", "goal", "goal-distance", "goal-clamped", "goal-behind"])
def test_frame_options_equal_command(cli, motorcycle, options):
    cfg = str(CONFIG_DIR / "motorcycle.yaml")
    j = run_cli(cli, cli_pair_args(motorcycle["left"], motorcycle["right"], motorcycle["calib"], cfg, **options))
    mine = python_pair(motorcycle["left"], motorcycle["right"], motorcycle["calib"], cfg, **options)
    assert_decision_matches(j, mine["decision"])


@pytest.mark.parametrize("index, depth_file, left", [
    (0, "middlebury2014-motorcycle/gt_disp.pfm", "middlebury2014-motorcycle/left.png"),
    (0, "middlebury2014-motorcycle/gt_disp.pfm", None),
    (2, "middlebury2006-aloe/gt_disp.pfm", "middlebury2006-aloe/left.png"),
], ids=["motorcycle", "motorcycle-no-left", "aloe"])
def test_depth_file_equals_command(cli, pairs, index, depth_file, left):
    """`depthavoid depth`: a depth file (DepthImage.load) instead of a matched pair."""
    cfg = str(CONFIG_DIR / "motorcycle.yaml")
    calib_path = pairs[index]["calib"]
    args = ["depth", DATA_DIR / depth_file, "--calib", calib_path, "--config", cfg]
    if left:
        args += ["--left", DATA_DIR / left]
    j = run_cli(cli, args)
    config = da.read_config(cfg)
    depth = da.DepthImage.load(str(DATA_DIR / depth_file))
    calib = da.load_calibration(calib_path, (depth.width, depth.height))
    # Without --left the command uses a flat gray image of value 64.
    image = da.read_image(str(DATA_DIR / left)) if left else np.full((depth.height, depth.width), 64, np.uint8)
    decision = da.ObstacleAvoider(calib.geometry, config.avoider).process(image, depth)
    assert_decision_matches(j, decision)


def test_config_written_from_python_equals_command(cli, motorcycle, tmp_path):
    """A config changed and written from Python (write_config), with a camera mount, read by both."""
    config = da.read_config(str(CONFIG_DIR / "motorcycle.yaml"))
    config.avoider.corridor.radius_m = 0.12
    config.avoider.mount = da.CameraMount.forward_looking_frd(-10.0, np.array([0.1, 0.0, -0.05]))
    config.matcher.block_size = 7
    path = tmp_path / "mounted.yaml"
    da.write_config(str(path), config)
    j = run_cli(cli, cli_pair_args(motorcycle["left"], motorcycle["right"], motorcycle["calib"], str(path)))
    mine = python_pair(motorcycle["left"], motorcycle["right"], motorcycle["calib"], str(path))
    assert_decision_matches(j, mine["decision"])
    assert not np.allclose(mine["decision"].target_vehicle, mine["decision"].target_cam)  # the mount acted


def test_default_config_yaml_equals_command(cli):
    text = subprocess.run([cli, "config"], capture_output=True, text=True, check=True).stdout
    assert da.config_to_yaml(da.FileConfig()) == text
