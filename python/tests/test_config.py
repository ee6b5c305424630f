"""(4) The YAML config: every key the library writes is a field reachable from Python with the same
value, and write_config / read_config round-trip every field."""

import copy

import numpy as np
import yaml

import depthavoid as da
from support import CONFIG_DIR


def parse(text):
    """The library's YAML (OpenCV's '%YAML:1.0' first line dropped) as a dict."""
    lines = text.splitlines()
    assert lines[0] == "%YAML:1.0"
    return yaml.safe_load("\n".join(lines[1:]))


def leaves(tree, prefix=()):
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from leaves(value, prefix + (key,))
        else:
            yield prefix + (key,), value


def field(config, path):
    """FileConfig field of a YAML key path: top-level keys are the avoider's, matcher.* the matcher's."""
    node = config.matcher if path[0] == "matcher" else config.avoider
    for name in path[1:] if path[0] == "matcher" else path:
        node = getattr(node, name)
    return node


def as_yaml_value(value):
    """A field's value as the YAML writes it (enums by name, flags 0/1, matrices row-major)."""
    if isinstance(value, da.Connectivity):
        return int(value)
    if isinstance(value, (da.CorridorModel, da.SkyRule, da.SpeckRule, da.MatcherAlgorithm)):
        return value.name
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, np.ndarray):
        return [float(x) for x in value.reshape(-1)]  # row-major, as the YAML
    return value


def assert_fields_match_yaml(config):
    tree = parse(da.config_to_yaml(config))
    paths = list(leaves(tree))
    assert len(paths) > 60  # every field of AvoiderConfig and StereoMatcherConfig
    for path, value in paths:
        mine = as_yaml_value(field(config, path))
        if isinstance(value, float) or isinstance(mine, float):
            assert float(mine) == float(value), path
        else:
            assert mine == value, (path, mine, value)
    return paths


def python_fields(obj, prefix=()):
    """Every read-write property of a bound config struct, recursively (leaf paths)."""
    out = []
    for name, attr in vars(type(obj)).items():
        if isinstance(attr, property) and attr.fset is not None:
            value = getattr(obj, name)
            if type(value).__module__ == "depthavoid" and not hasattr(type(value), "__members__"):
                out += python_fields(value, prefix + (name,))
            else:
                out.append(prefix + (name,))
    return out


def test_every_yaml_key_is_a_field_with_its_value():
    assert_fields_match_yaml(da.FileConfig())
    assert_fields_match_yaml(da.read_config(str(CONFIG_DIR / "motorcycle.yaml")))
    assert_fields_match_yaml(da.read_config(str(CONFIG_DIR / "paper.yaml")))


def test_every_python_field_is_a_yaml_key():
    tree = parse(da.config_to_yaml(da.FileConfig()))
    keys = {path for path, _ in leaves(tree)}
    config = da.FileConfig()
    fields = {p for p in python_fields(config.avoider)} | {("matcher",) + p for p in python_fields(config.matcher)}
    assert fields == keys, (sorted(fields - keys), sorted(keys - fields))


def test_the_files_keys_are_read_into_the_fields():
    for name in ["motorcycle.yaml", "paper.yaml"]:
        text = (CONFIG_DIR / name).read_text()
        written = parse(text) if text.startswith("%YAML") else yaml.safe_load(text)
        config = da.read_config(str(CONFIG_DIR / name))
        for path, value in leaves(written):
            assert as_yaml_value(field(config, path)) == value, (name, path)


# A valid non-default value for every field (the test data of the round trip).
CHANGES = {
    "corridor.decision_distance_m": 12.5, "corridor.radius_m": 0.75, "selection.target_distance_m": 9.25, "corridor.model": "paper",
    "corridor.near_distance_m": 4.5, "corridor.max_unseen_fraction": 0.125, "corridor.allow_outside_image": True,
    "vehicle.max_speed_mps": 3.5, "vehicle.max_acceleration_mps2": 1.25, "vehicle.latency_s": 0.3,
    "unseen_columns.left": 7, "unseen_columns.right": 3,
    "stages.near_field.enabled": False, "stages.near_field.range_m": 8.5, "stages.near_field.max_age_s": 11.0,
    "stages.near_field.cell_size_m": 0.35, "stages.near_field.capacity": 1000,
    "stages.near_field.max_turn_rate_dps": 45.0, "stages.near_field.max_age_without_pose_s": 1.5, "corridor.disparity_sigma_px": 0.25,
    "stages.unmatched.enabled": False, "stages.unmatched.max_disparity_px": 63.0,
    "stages.unmatched.occlusion_slack_px": 3.5, "stages.unmatched.min_texture": 2.5,
    "stages.speck.enabled": False, "stages.speck.max_difference": 20, "stages.speck.min_segment_size": 77, "stages.speck.connectivity": "four",
    "stages.speck.rule": "obstacle_size", "stages.speck.min_obstacle_size_m": 0.125,
    "stages.speck.min_obstacle_pixels": 9,
    "stages.sky.min_top_width_fraction": 0.375, "stages.sky.max_enclosed_fraction": 0.625,
    "stages.sky.enabled": False, "stages.sky.rule": "paper", "stages.sky.texture_threshold": 6, "stages.sky.brightness_threshold": 170,
    "stages.sky.require_top_connected": True, "selection.pyramid_top_level": 6, "selection.quadtree.max_level": 4, "selection.quadtree.min_level": 1,
    "selection.ring.step1_spacing_px": 3, "selection.ring.step2_spacing_px": 5, "selection.ring.step1_radius_px": 6.5,
    "selection.ring.step2_radius_px": 21.5, "stages.tracker.enabled": False, "stages.tracker.window_px": 15, "stages.tracker.pyramid_levels": 2,
    "stages.tracker.max_iterations": 20, "stages.tracker.epsilon_px": 0.02, "stages.tracker.max_forward_backward_error_px": 2.5,
    "selection.cost.distance_per_m": -0.01, "selection.cost.azimuth_per_rad": 2.0, "selection.cost.elevation_per_rad": 0.5,
    "selection.cost.distance_cap_m": 50.0, "selection.test_all_candidates": True, "selection.turn_to_goal_behind": False,
    "selection.budget.max_corridor_tests": 123, "selection.budget.max_selection_us": 750.0,
    "frames.max_gap_s": 2.0, "frames.max_age_s": 0.25,
    "matcher.algorithm": "bm", "matcher.nearest_distance_m": 1.5, "matcher.num_disparities": 64,
    "matcher.min_disparity": 2, "matcher.block_size": 9, "matcher.p1": 100, "matcher.p2": 400,
    "matcher.disp12_max_diff": 2, "matcher.pre_filter_cap": 40, "matcher.uniqueness_ratio": 12,
    "matcher.speckle_window_size": 50, "matcher.speckle_range": 3, "matcher.sgbm_full_dp": True,
    "matcher.bm_texture_threshold": 12, "matcher.min_texture": 1.5, "matcher.lr_max_difference_px": 1.0,
    "matcher.disparity_sigma_px": 0.75,
}
ENUMS = {"corridor.model": da.CorridorModel, "stages.sky.rule": da.SkyRule, "stages.speck.connectivity": da.Connectivity,
         "stages.speck.rule": da.SpeckRule,
         "matcher.algorithm": da.MatcherAlgorithm}


def changed_config():
    config = da.FileConfig()
    for key, value in CHANGES.items():
        path = key.split(".")
        owner = config.matcher if path[0] == "matcher" else config.avoider
        names = path[1:] if path[0] == "matcher" else path
        for name in names[:-1]:
            owner = getattr(owner, name)  # nested structs are changed in place
        setattr(owner, names[-1], ENUMS[key].__members__[value] if key in ENUMS else value)
    # The mounting: a pitched FRD camera, 10 cm ahead.
    config.avoider.mount = da.CameraMount.forward_looking_frd(-12.0, np.array([0.1, 0.0, -0.05]))
    return config


def test_round_trip_of_every_field(tmp_path):
    config = changed_config()
    config.avoider.validate()
    config.matcher.validate()
    default = da.FileConfig()
    for key in CHANGES:  # each change took: the field differs from its default
        path = tuple(key.split("."))
        assert as_yaml_value(field(config, path)) != as_yaml_value(field(default, path)), key
    assert not np.array_equal(config.avoider.mount.R_vehicle_cam, default.avoider.mount.R_vehicle_cam)
    assert config != default
    path = tmp_path / "all.yaml"
    da.write_config(str(path), config)
    back = da.read_config(str(path))
    assert back == config
    assert da.config_to_yaml(back) == da.config_to_yaml(config)
    np.testing.assert_array_equal(back.avoider.mount.R_vehicle_cam, config.avoider.mount.R_vehicle_cam)
    np.testing.assert_array_equal(back.avoider.mount.t_vehicle_cam, config.avoider.mount.t_vehicle_cam)
    # Every key the test changed plus the two matrices: nothing left out of CHANGES.
    keys = {".".join(p) for p, _ in leaves(parse(path.read_text()))}
    assert keys == set(CHANGES) | {"mount.R_vehicle_cam", "mount.t_vehicle_cam"}
    assert_fields_match_yaml(back)


def test_read_over_a_base_config(tmp_path):
    base = da.FileConfig()
    base.avoider.corridor.radius_m = 0.42
    small = tmp_path / "small.yaml"
    small.write_text("corridor:\n  decision_distance_m: 7.0\nselection:\n  target_distance_m: 7.0\n")
    config = da.read_config(str(small), base)
    assert config.avoider.corridor.decision_distance_m == 7.0
    assert config.avoider.corridor.radius_m == 0.42  # absent keys keep the base's value
    assert base.avoider.corridor.decision_distance_m == 30.0  # the base is not changed


def test_copies_are_independent():
    config = da.AvoiderConfig()
    other = copy.deepcopy(config)
    other.stages.speck.min_segment_size = 5
    other.mount.t_vehicle_cam = [1.0, 2.0, 3.0]
    assert config.stages.speck.min_segment_size == 100
    assert config != other and config == da.AvoiderConfig()
    np.testing.assert_array_equal(other.mount.t_vehicle_cam, [1.0, 2.0, 3.0])
