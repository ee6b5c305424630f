"""Helpers shared by the Python tests (the fixtures are in conftest.py).

Environment (set by CTest, see python/CMakeLists.txt):
  PYTHONPATH            the directory holding the built module depthavoid.<abi>.so
  DEPTHAVOID_CLI        the `depthavoid` command, the C++ reference (tests marked `cli`)
  DEPTHAVOID_DATA_DIR   the bundled data, examples/data
  DEPTHAVOID_SOURCE_DIR the top of the repository (configs, the example script)
"""

import json
import math
import os
import pathlib
import subprocess

import numpy as np

import depthavoid as da

HERE = pathlib.Path(__file__).resolve().parent
SOURCE_DIR = pathlib.Path(os.environ.get("DEPTHAVOID_SOURCE_DIR", HERE.parent.parent))
DATA_DIR = pathlib.Path(os.environ.get("DEPTHAVOID_DATA_DIR", SOURCE_DIR / "examples" / "data"))
CONFIG_DIR = SOURCE_DIR / "examples" / "config"

# Every bundled image pair: (name, left, right, calibration). Only Motorcycle comes with a
# calibration; the others get a nominal geometry YAML written at test time (nominal_geometry).
PAIRS = [
    ("motorcycle", "middlebury2014-motorcycle/left.png", "middlebury2014-motorcycle/right.png",
     "middlebury2014-motorcycle/calib.txt"),
    ("cones", "middlebury2003-cones/left.png", "middlebury2003-cones/right.png", None),
    ("aloe", "middlebury2006-aloe/left.png", "middlebury2006-aloe/right.png", None),
    ("rubberwhale", "middlebury-flow-rubberwhale/rubberwhale1.png",
     "middlebury-flow-rubberwhale/rubberwhale2.png", None),
]
CONFIGS = [None, "motorcycle.yaml", "paper.yaml"]


def nominal_geometry(width, height):
    """A plausible rig for a pair without calibration: f = the larger side (a 53 degree view),
    principal point at the centre, the 0.16 m baseline of Middlebury's 2003 rig."""
    side = max(width, height)
    return da.StereoGeometry(focal_px=float(side), cx_px=0.5 * (width - 1), cy_px=0.5 * (height - 1),
                             baseline_m=0.16, width=width, height=height)


def run_cli(cli_path, args, expect_ok=True):
    """Runs the command; returns the parsed JSON line (expect_ok) or (returncode, stderr)."""
    proc = subprocess.run([cli_path] + [str(a) for a in args], capture_output=True, text=True, timeout=120)
    if not expect_ok:
        return proc.returncode, proc.stderr
    assert proc.returncode == 0, f"depthavoid {' '.join(map(str, args))} failed: {proc.stderr}"
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stdout
    return json.loads(lines[0])


def cli_error_message(stderr):
    """The library's message from the command's 'depthavoid: error: MESSAGE' line (prefix dropped)."""
    prefix = "depthavoid: error: "
    lines = [line for line in stderr.splitlines() if line.startswith(prefix)]
    assert len(lines) == 1, stderr
    return lines[0][len(prefix):]


def library_message(error):
    """A depthavoid.Error's message without the library's 'depthavoid: ' prefix (as the command prints it)."""
    text = str(error)
    assert text.startswith("depthavoid: "), text
    return text[len("depthavoid: "):]


def close(a, b):
    """Equal up to the printing precision of the command's JSON (shortest round-trip doubles)."""
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)


def assert_vector(json_value, array, what):
    assert len(json_value) == len(array), what
    for k, (x, y) in enumerate(zip(json_value, array)):
        assert x is not None and close(x, float(y)), f"{what}[{k}]: command {x}, Python {y}"


# How each field of the command's decision JSON is found on a Decision.
COUNT_FIELDS = ["specks_removed", "sky_pixels", "occlusion_pixels", "too_near_pixels", "unknown_pixels", "dark_cells",
                "candidates", "corridors_tested", "corridors_unseen", "cells_visited"]
TIMING_FIELDS = ["matching", "prepare", "speck", "sky", "pyramid", "tracking", "select", "total"]


def assert_decision_matches(j, d):
    """Every field of the command's decision JSON `j` against the Python Decision `d` (timings: keys only)."""
    compared = set()

    def field(name):
        compared.add(name)
        return j[name]

    assert field("source") == d.source.name
    pixel = field("pixel")
    if pixel is None:
        assert d.hover and np.isnan(d.pixel).all()
    else:
        assert not d.hover
        assert_vector(pixel, d.pixel, "pixel")
    assert_vector(field("target_camera"), d.target_cam, "target_camera")
    assert_vector(field("target_vehicle"), d.target_vehicle, "target_vehicle")
    free = field("free_distance_m")
    if free is None:
        assert math.isinf(d.free_distance_m)
    else:
        assert close(free, d.free_distance_m), (free, d.free_distance_m)
    far = field("free_distance_far_m")
    if far is None:
        assert math.isinf(d.free_distance_far_m)
    else:
        assert close(far, d.free_distance_far_m), (far, d.free_distance_far_m)
    assert field("yaw_hint") == d.yaw_hint.name
    assert close(field("decision_distance_m"), d.decision_distance_m)
    assert field("goal_clamped") == d.goal_clamped
    assert field("goal_behind") == d.goal_behind
    assert field("budget_exhausted") == d.budget_exhausted
    counts = field("counts")
    assert set(counts) == set(COUNT_FIELDS), sorted(counts)
    for name in COUNT_FIELDS:
        assert counts[name] == getattr(d.counts, name), name
    timings = field("timings_us")
    assert set(timings) == set(TIMING_FIELDS), sorted(timings)
    for name in TIMING_FIELDS[1:]:
        assert getattr(d.timings, name + "_us") >= 0
    # A field the command writes but this comparison does not know would go unchecked.
    assert compared == set(j), f"fields not compared: {sorted(set(j) - compared)}"
    # to_dict() is the same layout.
    mine = d.to_dict()
    assert set(mine) == set(j)
    for key in set(j) - {"timings_us"}:
        if isinstance(j[key], float):
            assert close(j[key], mine[key]), key
        elif isinstance(j[key], list):
            assert_vector(j[key], mine[key], key)
        else:
            assert j[key] == mine[key], key


def python_pair(left_path, right_path, calib_path, config_path=None, velocity=None, goal=None,
                goal_distance=None, check_rectified=True):
    """What `depthavoid pair` does, through the Python API: returns a dict with the decision, the
    images, the raw depth and the avoider."""
    config = da.read_config(str(config_path)) if config_path else da.FileConfig()
    left = da.read_image(left_path)
    right = da.read_image(right_path)
    calib = da.load_calibration(calib_path, (left.shape[1], left.shape[0]))
    assert calib.rectifier is None  # the bundled pairs are rectified
    if check_rectified:
        da.check_rectified_pair(left, right)
    matcher = da.StereoMatcher(calib.geometry, config.matcher)
    depth = matcher.compute(left, right)
    avoider = da.ObstacleAvoider(calib.geometry, da.with_matcher(config.avoider, matcher))
    decision = avoider.process(left, depth, v_cam=velocity, goal_direction_cam=goal, goal_distance_m=goal_distance)
    return {"decision": decision, "left": left, "right": right, "depth": depth, "avoider": avoider,
            "geometry": calib.geometry, "config": config}


def cli_pair_args(left_path, right_path, calib_path, config_path=None, velocity=None, goal=None,
                  goal_distance=None, out=None):
    args = ["pair", left_path, right_path, "--calib", calib_path]
    if config_path:
        args += ["--config", config_path]
    if velocity is not None:
        args += ["--velocity", ",".join(repr(float(v)) for v in velocity)]
    if goal is not None:
        args += ["--goal", ",".join(repr(float(v)) for v in goal)]
    if goal_distance is not None:
        args += ["--goal-distance", repr(float(goal_distance))]
    if out is not None:
        args += ["--out", out]
    return args
