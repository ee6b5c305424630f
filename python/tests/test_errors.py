"""(2) Bad input raises depthavoid.Error (a ValueError) with the library's message.

Where the command can make the same mistake, its message (stderr, 'depthavoid: error: ...') is
the expected one; otherwise the message must name what the library checks (the function, the
field and the offending value given here).
"""

import cv2
import numpy as np
import pytest

import depthavoid as da
from support import CONFIG_DIR, cli_error_message, cli_pair_args, library_message, run_cli


def test_error_is_a_value_error():
    assert issubclass(da.Error, ValueError)
    with pytest.raises(ValueError):
        da.StereoGeometry.from_fov(0, 480, 1.0, 0.3)


@pytest.mark.cli
def test_invalid_config_field_same_message_as_command(cli, motorcycle, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("corridor:\n  radius_m: -1\n")
    returncode, stderr = run_cli(cli, cli_pair_args(motorcycle["left"], motorcycle["right"], motorcycle["calib"],
                                                    str(bad)), expect_ok=False)
    assert returncode != 0
    expected = cli_error_message(stderr)
    with pytest.raises(da.Error) as error:
        da.read_config(str(bad))
    assert library_message(error.value) == expected
    # The same field set from Python: validate(), the avoider and set_config() say what the file's
    # reader said after "config '<path>': ".
    field_message = expected.split("': ", 1)[1]
    config = da.AvoiderConfig()
    config.corridor.radius_m = -1
    with pytest.raises(ValueError) as error:
        config.validate()
    assert library_message(error.value) == field_message
    geometry = da.read_middlebury_calibration(motorcycle["calib"])
    with pytest.raises(da.Error) as error:
        da.ObstacleAvoider(geometry, config)
    assert library_message(error.value) == field_message
    avoider = da.ObstacleAvoider(geometry)
    with pytest.raises(da.Error) as error:
        avoider.set_config(config)
    assert library_message(error.value) == field_message
    assert avoider.config.corridor.radius_m == da.AvoiderConfig().corridor.radius_m  # the old config stays


@pytest.mark.cli
@pytest.mark.parametrize("text", ["stages:\n  speck:\n    max_diff: 3\n", "stages:\n  tracker:\n    enabled: true\n",
                                  "matcher:\n  algorithm: sgm\n", "selection:\n  quadtree:\n    min_level: 6\n",
                                  "tracking: 0\n"],
                         ids=["unknown-key", "flag-kind", "algorithm", "range", "ungrouped-key"])
def test_config_file_errors_same_as_command(cli, motorcycle, tmp_path, text):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    returncode, stderr = run_cli(cli, cli_pair_args(motorcycle["left"], motorcycle["right"], motorcycle["calib"],
                                                    str(bad)), expect_ok=False)
    assert returncode != 0
    with pytest.raises(da.Error) as error:
        da.read_config(str(bad))
    assert library_message(error.value) == cli_error_message(stderr)


@pytest.mark.cli
def test_missing_calibration_same_message_as_command(cli, motorcycle, tmp_path):
    missing = str(tmp_path / "no-such-calib.txt")
    returncode, stderr = run_cli(cli, cli_pair_args(motorcycle["left"], motorcycle["right"], missing),
                                 expect_ok=False)
    assert returncode != 0
    with pytest.raises(da.Error) as error:
        da.load_calibration(missing, (741, 497))
    assert library_message(error.value) == cli_error_message(stderr)


@pytest.mark.cli
def test_bad_geometry_file_same_message_as_command(cli, motorcycle, tmp_path):
    bad = tmp_path / "geometry.yaml"
    good = da.read_middlebury_calibration(motorcycle["calib"])
    bad_geometry = da.StereoGeometry(focal_px=-good.focal_px, cx_px=good.cx_px, cy_px=good.cy_px,
                                     baseline_m=good.baseline_m, width=good.width, height=good.height)
    # The good geometry as the library writes it, then its focal length made negative.
    da.write_geometry_yaml(str(bad), good)
    lines = bad.read_text().splitlines()
    lines = [f"focal_px: {bad_geometry.focal_px!r}" if line.startswith("focal_px:") else line for line in lines]
    bad.write_text("\n".join(lines) + "\n")
    returncode, stderr = run_cli(cli, cli_pair_args(motorcycle["left"], motorcycle["right"], str(bad)),
                                 expect_ok=False)
    assert returncode != 0
    expected = cli_error_message(stderr)
    with pytest.raises(da.Error) as error:
        da.load_calibration(str(bad))
    assert library_message(error.value) == expected
    # The geometry's own check says the same about the field.
    with pytest.raises(da.Error) as error:
        bad_geometry.validate()
    assert library_message(error.value) in expected


@pytest.mark.cli
def test_missing_image_same_message_as_command(cli, motorcycle, tmp_path):
    missing = str(tmp_path / "no-such-left.png")
    returncode, stderr = run_cli(cli, cli_pair_args(missing, motorcycle["right"], motorcycle["calib"]),
                                 expect_ok=False)
    assert returncode != 0
    with pytest.raises(da.Error) as error:
        da.read_image(missing)
    assert library_message(error.value) == cli_error_message(stderr)


@pytest.mark.cli
def test_unrectified_pair_same_message_as_command(cli, motorcycle, tmp_path):
    left = da.read_image(motorcycle["left"])
    right = np.roll(da.read_image(motorcycle["right"]), 6, axis=0)  # 6 px lower: not rectified
    right_path = tmp_path / "right-shifted.png"
    assert cv2.imwrite(str(right_path), right)
    returncode, stderr = run_cli(cli, cli_pair_args(motorcycle["left"], str(right_path), motorcycle["calib"]),
                                 expect_ok=False)
    assert returncode != 0
    with pytest.raises(da.Error) as error:
        da.check_rectified_pair(left, right)
    assert library_message(error.value) == cli_error_message(stderr)
    assert da.vertical_disparity_px(left, right) > 1.5


def test_wrong_size_depth_names_both_sizes(motorcycle):
    geometry = da.read_middlebury_calibration(motorcycle["calib"])
    avoider = da.ObstacleAvoider(geometry)
    left = np.zeros((100, 120), np.uint8)
    depth = np.full((100, 120), -16, np.int16)
    with pytest.raises(da.Error) as error:
        avoider.process(left, depth)
    message = library_message(error.value)
    assert "ObstacleAvoider::process" in message
    assert "120x100" in message and f"{geometry.width}x{geometry.height}" in message


def test_left_and_depth_sizes_must_agree(motorcycle):
    geometry = da.read_middlebury_calibration(motorcycle["calib"])
    avoider = da.ObstacleAvoider(geometry)
    left = np.zeros((geometry.height, geometry.width - 1), np.uint8)
    depth = np.full((geometry.height, geometry.width), -16, np.int16)
    with pytest.raises(da.Error) as error:
        avoider.process(left, depth)
    assert f"{geometry.width - 1}x{geometry.height}" in library_message(error.value)


def test_depth_of_another_dtype_is_refused_by_the_library():
    # float32 is an OpenCV type (CV_32FC1): the library's own check refuses it as raw d values.
    with pytest.raises(da.Error) as error:
        da.DepthImage(np.zeros((4, 4), np.float32))
    assert library_message(error.value).startswith("DepthImage")
    # int64 has no OpenCV type: the binding refuses it, naming the dtype.
    with pytest.raises(da.Error) as error:
        da.DepthImage(np.zeros((4, 4), np.int64))
    assert "int64" in str(error.value)
    with pytest.raises(da.Error):
        da.DepthImage(np.zeros((4, 4, 2, 1), np.int16))


def test_bad_geometry_and_frame_values():
    with pytest.raises(da.Error) as error:
        da.StereoGeometry(focal_px=500, cx_px=1, cy_px=1, baseline_m=0, width=10, height=10).validate()
    assert "StereoGeometry.baseline_m = 0" in library_message(error.value)
    geometry = da.StereoGeometry.from_fov(64, 48, 1.0, 0.3)
    avoider = da.ObstacleAvoider(geometry)
    left = np.zeros((48, 64), np.uint8)
    depth = np.full((48, 64), -16, np.int16)
    with pytest.raises(da.Error) as error:
        avoider.process(left, depth, v_cam=(np.nan, 0, 1))
    assert "frame.v_cam" in library_message(error.value)
    with pytest.raises(da.Error) as error:
        avoider.process(left, depth, goal_distance_m=3.0)
    assert "goal_distance_m" in library_message(error.value)
    avoider.process(left, depth, timestamp_s=2.0)
    with pytest.raises(da.Error) as error:
        avoider.process(left, depth, timestamp_s=1.0)
    assert "goes backwards" in library_message(error.value)


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError):
        da.AvoiderConfig(decision_distance=3.0)
    config = da.AvoiderConfig(corridor=da.CorridorConfig(decision_distance_m=3.0),
                              selection=da.SelectionConfig(target_distance_m=3.0))
    assert config.corridor.decision_distance_m == 3.0 and config.selection.target_distance_m == 3.0
    config.validate()


def test_motorcycle_config_is_valid():
    da.read_config(str(CONFIG_DIR / "motorcycle.yaml")).avoider.validate()
