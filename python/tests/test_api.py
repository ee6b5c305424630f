"""The lower-level API: each step on its own reproduces what ObstacleAvoider did, the geometry and
calibration helpers, and the sequences (several frames, tracking) against `depthavoid sequence`."""

import json
import math
import shutil
import subprocess

import numpy as np
import pytest

import depthavoid as da
from support import CONFIG_DIR, DATA_DIR, assert_decision_matches, python_pair


@pytest.fixture(scope="module")
def processed(motorcycle):
    """The Motorcycle pair through the avoider, with the default config and with motorcycle.yaml."""
    return {name: python_pair(motorcycle["left"], motorcycle["right"], motorcycle["calib"],
                              None if name == "defaults" else str(CONFIG_DIR / name))
            for name in ["defaults", "motorcycle.yaml"]}


def blind_columns(depth, config):
    a = depth.array()
    a[:, :config.unseen_columns.left] = da.DepthImage.kInvalid
    if config.unseen_columns.right:
        a[:, a.shape[1] - config.unseen_columns.right:] = da.DepthImage.kInvalid


def near_end(depth, config):
    """The safe model's near end of d +- sigma: sigma added to every measured disparity."""
    shift = round(config.corridor.disparity_sigma_px * 16)
    if config.corridor.model != da.CorridorModel.safe or shift <= 0:
        return
    a = depth.array()
    measured = a > 0
    a[measured] = np.minimum(a[measured].astype(np.int32) + shift, 32767).astype(np.int16)


@pytest.mark.parametrize("name", ["defaults", "motorcycle.yaml"])
def test_cleaning_steps_reproduce_the_avoider(processed, name):
    m = processed[name]
    config = m["avoider"].config
    d = m["decision"]
    manual = m["depth"].clone()
    assert (da.remove_specks(manual, config.stages.speck, da.SpeckFilterWorkspace(), m["avoider"].geometry)
            == d.counts.specks_removed)
    sky = da.detect_sky(manual, m["left"], config.stages.sky, da.SkyDetectorWorkspace()) if config.stages.sky.enabled else 0
    assert sky == d.counts.sky_pixels
    if config.corridor.model == da.CorridorModel.safe and config.stages.unmatched.enabled:
        w = manual.array().shape[1]
        u = da.explain_unmatched(manual, m["left"], config.stages.unmatched, config.unseen_columns.left,
                                 w - 1 - config.unseen_columns.right)
        assert (u.occlusion, u.too_near, u.unknown) == (
            d.counts.occlusion_pixels, d.counts.too_near_pixels, d.counts.unknown_pixels)
        assert u.occlusion > 0
    blind_columns(manual, config)
    near_end(manual, config)
    np.testing.assert_array_equal(manual.array(), m["avoider"].filtered_depth().array())
    assert d.counts.specks_removed > 0


def test_pyramid_levels_are_2x2_maxima(processed):
    m = processed["motorcycle.yaml"]
    top = m["avoider"].config.selection.pyramid_top_level
    pyramid = da.DisparityPyramid(m["avoider"].filtered_depth(), top)
    mine = m["avoider"].pyramid()
    assert pyramid.top_level() == top and mine.top_level() == top
    for k in range(1, top + 1):
        below = pyramid.level(k - 1)
        expected = below.reshape(below.shape[0] // 2, 2, below.shape[1] // 2, 2).max(axis=(1, 3))
        np.testing.assert_array_equal(pyramid.level(k), expected)
        np.testing.assert_array_equal(mine.level(k), pyramid.level(k))
    assert pyramid.max_value() == m["avoider"].filtered_depth().array().max()


def test_corridor_tests_reproduce_the_avoider(processed):
    m = processed["motorcycle.yaml"]
    avoider, geometry = m["avoider"], m["geometry"]
    pyramid, rule = avoider.pyramid(), avoider.config.corridor
    tested = avoider.tested_corridors()
    assert any(t.free for t in tested) and any(not t.free for t in tested)
    for t in tested[:40]:
        query = avoider.query_for(t.x_px, t.y_px)
        cells = []
        result = da.test_corridor(pyramid, geometry, rule, query, lambda *cell: cells.append(cell))
        assert result.free == t.free and result.seen == t.seen
        assert math.isclose(query.radius_m, t.radius_m)
        if result.free:
            assert result.obstacle_distance_m == t.obstacle_distance_m
        assert len(cells) == result.cells_visited
        assert all(isinstance(c[3], da.CellOutcome) for c in cells)
        assert result == da.test_corridor(pyramid, geometry, rule, query)
        # The reference: free only when the brute force is free, then at the same distance.
        if result.free:
            brute = da.test_corridor_brute_force(avoider.filtered_depth(), geometry, rule, query)
            assert brute.free and brute.obstacle_distance_m == result.obstacle_distance_m


def test_quadtree_reproduces_the_dark_cells(processed):
    m = processed["motorcycle.yaml"]
    config = m["avoider"].config
    cells = da.quadtree_candidates(m["avoider"].pyramid(), m["geometry"], m["decision"].decision_distance_m,
                                   config.selection.quadtree)
    assert cells == m["avoider"].dark_cells() and len(cells) == m["decision"].counts.dark_cells > 0


def test_decision_target_is_on_the_chosen_ray(processed):
    d = processed["motorcycle.yaml"]["decision"]
    g = processed["motorcycle.yaml"]["geometry"]
    assert not d.hover
    np.testing.assert_allclose(g.pixel_from_point(d.target_cam), d.pixel, atol=1e-9)
    np.testing.assert_allclose(d.target_vehicle, d.target_cam)  # identity mount


def test_geometry_conversions(motorcycle):
    g = da.read_middlebury_calibration(motorcycle["calib"])
    assert g == da.load_calibration(motorcycle["calib"]).geometry
    assert da.load_calibration(motorcycle["calib"]).format == "middlebury"
    p = g.point_from_pixel(100.25, 300.5, 4.0)
    np.testing.assert_allclose(g.pixel_from_point(p), [100.25, 300.5])
    assert math.isclose(g.depth_from_disparity(g.disparity_from_depth(3.3)), 3.3)
    assert math.isinf(g.depth_from_disparity(-g.doffs_px))
    assert math.isclose(np.linalg.norm(g.ray_direction(3.0, 4.0)), 1.0)
    assert g.contains(0, 0) and not g.contains(g.width, 0)
    half = g.scaled(g.width // 2 + 1, g.height // 2 + 1)
    assert half.width == g.width // 2 + 1 and half.focal_px < g.focal_px
    fov = da.StereoGeometry.from_fov(640, 480, math.radians(64), 0.3)
    assert math.isclose(fov.focal_px, 320 / math.tan(math.radians(32)))


def test_geometry_yaml_round_trip(tmp_path):
    g = da.StereoGeometry.from_fov(320, 240, 1.1, 0.25)
    g.doffs_px = 1.5
    path = tmp_path / "geometry.yaml"
    da.write_geometry_yaml(str(path), g)
    assert da.read_geometry_yaml(str(path)) == g
    calib = da.load_calibration(str(path))
    assert calib.format == "depthavoid" and calib.geometry == g and calib.rectifier is None


def test_mount_turns_the_camera_frame_into_frd():
    mount = da.CameraMount.forward_looking_frd()
    np.testing.assert_allclose(mount.R_vehicle_cam @ [0, 0, 1], [1, 0, 0])  # forward
    np.testing.assert_allclose(mount.R_vehicle_cam @ [1, 0, 0], [0, 1, 0])  # right
    flu = da.CameraMount.forward_looking_flu()
    np.testing.assert_allclose(flu.R_vehicle_cam @ [0, 1, 0], [0, 0, -1])  # down is -up
    config = da.AvoiderConfig()
    config.mount = mount
    np.testing.assert_array_equal(config.mount.R_vehicle_cam, mount.R_vehicle_cam)


def test_matcher_config_and_columns(motorcycle):
    g = da.read_middlebury_calibration(motorcycle["calib"])
    matcher = da.StereoMatcher(g)
    resolved = da.StereoMatcherConfig().resolved(g)
    assert resolved.num_disparities > 0 and resolved.num_disparities % 16 == 0 and resolved.block_size > 0
    columns = matcher.unmatched_columns()
    assert columns.left >= resolved.num_disparities
    config = da.with_matcher(da.AvoiderConfig(), matcher)
    assert config.unseen_columns.left == columns.left and config.unseen_columns.right == columns.right
    assert da.StereoMatcherConfig.outdoor_sky().min_texture == 1.0


def test_pictures(processed):
    m = processed["motorcycle.yaml"]
    picture = da.render_chain(m["left"], m["depth"], m["avoider"], m["decision"])
    assert picture.dtype == np.uint8 and picture.ndim == 3 and picture.shape[2] == 3
    assert picture.shape[1] > 2 * m["left"].shape[1]
    scale = da.color_scale_for(m["depth"], m["geometry"])
    assert 0 < scale.near_m < scale.far_m
    colour = da.colorize_depth(m["depth"], m["geometry"], scale)
    assert colour.shape == m["left"].shape
    invalid = m["depth"].array() < 0
    assert (colour[invalid] == 255).all()  # invalid is white


def test_near_field_memory_with_a_pose(processed):
    m = processed["motorcycle.yaml"]
    avoider = da.ObstacleAvoider(m["geometry"], m["avoider"].config)
    pose = da.CameraPose()
    d0 = avoider.process(m["left"], m["depth"], pose=pose, timestamp_s=0.0)
    assert len(avoider.near_field().points()) > 0 and d0.counts.remembered_points == 0
    turned = da.CameraPose(R_world_cam=np.array([[0.8, 0, 0.6], [0, 1, 0], [-0.6, 0, 0.8]]))
    d1 = avoider.process(m["left"], m["depth"], pose=turned, timestamp_s=0.1)
    assert d1.counts.remembered_points == len(avoider.near_field().kept_points_cam()) > 0


def write_sequence(root, pairs, frames):
    for side in ["left", "right"]:
        (root / side).mkdir(parents=True)
    for k in range(frames):
        shutil.copy(pairs["left"], root / "left" / f"{k:03d}.png")
        shutil.copy(pairs["right"], root / "right" / f"{k:03d}.png")


@pytest.mark.cli
def test_image_pair_sequence_equals_command(cli, motorcycle, tmp_path):
    root = tmp_path / "seq"
    write_sequence(root, motorcycle, 3)
    cfg = str(CONFIG_DIR / "motorcycle.yaml")
    proc = subprocess.run([cli, "sequence", str(root), "--calib", motorcycle["calib"], "--config", cfg, "--fps", "5"],
                          capture_output=True, text=True, check=True)
    expected = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    assert len(expected) == 3
    config = da.read_config(cfg)
    geometry = da.load_calibration(motorcycle["calib"]).geometry
    sequence = da.ImagePairSequence(str(root), geometry, config.matcher, 5.0)
    assert len(sequence) == 3
    avoider = da.ObstacleAvoider(geometry, da.with_matcher(config.avoider,
                                                                     da.StereoMatcher(geometry, config.matcher)))
    sources = []
    for k, frame in enumerate(sequence):
        d = avoider.process(frame.left, frame.depth, timestamp_s=frame.timestamp_s)
        j = expected[k]
        assert j.pop("frame") == k
        assert j.pop("timestamp_s") == frame.timestamp_s == d.timestamp_s == k / 5.0
        assert_decision_matches(j, d)
        sources.append(d.source)
    assert sources[0] != sources[1]  # the later frames keep a direction the first one found
    assert sequence.next() is None


@pytest.mark.cli
def test_depth_file_sequence_equals_command(cli, motorcycle, tmp_path):
    root = tmp_path / "depthseq"
    (root / "depth").mkdir(parents=True)
    (root / "left").mkdir()
    for k in range(2):
        shutil.copy(DATA_DIR / "middlebury2014-motorcycle" / "gt_disp.pfm", root / "depth" / f"{k:03d}.pfm")
        shutil.copy(motorcycle["left"], root / "left" / f"{k:03d}.png")
    cfg = str(CONFIG_DIR / "motorcycle.yaml")
    proc = subprocess.run([cli, "sequence", str(root), "--calib", motorcycle["calib"], "--config", cfg],
                          capture_output=True, text=True, check=True)
    expected = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    geometry = da.load_calibration(motorcycle["calib"]).geometry
    avoider = da.ObstacleAvoider(geometry, da.read_config(cfg).avoider)
    frames = list(da.DepthFileSequence(str(root), geometry))
    assert len(frames) == len(expected) == 2
    for j, frame in zip(expected, frames):
        j.pop("frame"), j.pop("timestamp_s")
        assert_decision_matches(j, avoider.process(frame.left, frame.depth, timestamp_s=frame.timestamp_s))
