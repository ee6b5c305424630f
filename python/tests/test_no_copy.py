"""(3) NumPy arrays become DepthImages and Frame images without a copy where the layout allows,
and DepthImages become NumPy arrays without a copy."""

import copy
import gc
import weakref

import numpy as np

import depthavoid as da


def address(array):
    return array.__array_interface__["data"][0]


def test_c_contiguous_int16_is_wrapped():
    raw = np.arange(48 * 64, dtype=np.int16).reshape(48, 64)
    depth = da.DepthImage(raw)
    assert depth.data_address() == address(raw)
    assert (depth.width, depth.height) == (64, 48)
    # The same memory: a write on either side shows on the other.
    raw[3, 5] = 1234
    assert depth.at(5, 3) == 1234
    view = depth.array()
    assert address(view) == address(raw) and view.dtype == np.int16 and view.shape == (48, 64)
    view[7, 9] = -16
    assert raw[7, 9] == -16
    assert address(np.asarray(depth)) == address(raw)


def test_in_place_steps_write_into_the_wrapped_array():
    raw = np.full((40, 60), 320, np.int16)
    raw[10:12, 10:12] = 800  # a 4-pixel speck
    depth = da.DepthImage(raw)
    removed = da.remove_specks(depth, da.SpeckFilterConfig(min_segment_size=10, rule=da.SpeckRule.paper))
    assert removed == 4
    assert (raw[10:12, 10:12] == da.DepthImage.kInvalid).all()
    assert (raw[:10] == 320).all()


def test_wrapped_array_stays_alive_with_the_depth_image():
    raw = np.arange(100, dtype=np.int16).reshape(10, 10)
    alive = weakref.ref(raw.base if raw.base is not None else raw)
    depth = da.DepthImage(raw)
    del raw
    gc.collect()
    assert alive() is not None
    assert depth.at(3, 2) == 23
    shared = copy.copy(depth)  # shares the pixels, so it keeps the array alive too
    del depth
    gc.collect()
    assert alive() is not None and shared.at(9, 9) == 99
    del shared
    gc.collect()
    assert alive() is None


def test_view_keeps_the_pixels_alive():
    depth = da.DepthImage(16, 8, 320)
    view = depth.array()
    del depth
    gc.collect()
    assert (view == 320).all() and view.shape == (8, 16)


def test_row_strided_array_is_wrapped_and_other_layouts_copied():
    big = np.arange(40 * 100, dtype=np.int16).reshape(40, 100)
    columns = big[:, 10:70]  # rows at a stride of 100 elements: a cv::Mat with a row step
    assert not columns.flags["C_CONTIGUOUS"]
    depth = da.DepthImage(columns)
    assert depth.data_address() == address(columns)
    assert depth.at(0, 1) == big[1, 10]
    every_other = big[:, ::2]  # elements not contiguous: copied
    copied = da.DepthImage(every_other)
    assert copied.data_address() != address(every_other)
    np.testing.assert_array_equal(copied.array(), every_other)
    fortran = np.asfortranarray(big)
    np.testing.assert_array_equal(da.DepthImage(fortran).array(), big)
    assert da.DepthImage(fortran).data_address() != address(fortran)
    swapped = big.astype(big.dtype.newbyteorder(">"))
    np.testing.assert_array_equal(da.DepthImage(swapped).array(), big)


def test_read_only_array_is_copied_for_a_depth_image():
    raw = np.full((8, 8), 160, np.int16)
    raw.flags.writeable = False
    depth = da.DepthImage(raw)
    assert depth.data_address() != address(raw)
    da.remove_specks(depth, da.SpeckFilterConfig(rule=da.SpeckRule.paper))  # may write: the copy, not the caller's read-only array
    assert (raw == 160).all()


def test_frame_wraps_left_and_depth():
    left = np.zeros((48, 64, 3), np.uint8)
    raw = np.full((48, 64), -16, np.int16)
    frame = da.Frame(left=left, depth=raw, timestamp_s=1.5)
    assert frame.depth.data_address() == address(raw)
    assert address(frame.left) == address(left) and frame.left.shape == (48, 64, 3)
    assert not frame.left.flags.writeable  # the view given back is read-only
    # A read-only array is fine for the frame's inputs, which are only read.
    raw.flags.writeable = False
    assert da.Frame(depth=raw).depth.data_address() == address(raw)


def test_process_does_not_change_its_inputs():
    geometry = da.StereoGeometry.from_fov(64, 48, 1.0, 0.3)
    raw = np.full((48, 64), -16, np.int16)
    raw[20, 20:23] = 10  # 3 pixels: a speck (fewer than min_obstacle_pixels) for the avoider's copy
    before = raw.copy()
    left = np.full((48, 64), 200, np.uint8)  # bright and flat: sky where invalid
    decision = da.ObstacleAvoider(geometry).process(left, raw)
    assert decision.counts.specks_removed == 3
    np.testing.assert_array_equal(raw, before)


def test_outputs_are_views_of_the_library_images():
    depth = da.DepthImage(10, 6, 32)
    disparity = depth.to_disparity()
    assert disparity.dtype == np.float32 and disparity.shape == (6, 10)
    assert (disparity == 2.0).all()
    clone = depth.clone()
    assert clone.data_address() != depth.data_address()
    assert copy.deepcopy(depth).data_address() != depth.data_address()
    assert copy.copy(depth).data_address() == depth.data_address()


def test_conversions_round_trip():
    geometry = da.StereoGeometry.from_fov(12, 3, 1.0, 0.3)
    raw = np.array([[-16, 0, 16, 32, 100, 4095, 7, 1, 2, 3, 500, 900]] * 3, np.int16)
    depth = da.DepthImage(raw)
    disparity = depth.to_disparity()
    assert np.isinf(disparity[0, 0]) and disparity[0, 3] == 2.0
    np.testing.assert_array_equal(da.DepthImage.from_disparity(disparity).array(), raw)
    kitti = depth.to_kitti()
    assert kitti.dtype == np.uint16
    back = da.DepthImage.from_kitti(kitti).array()
    np.testing.assert_array_equal(back[raw > 0], raw[raw > 0])
    metric = depth.to_metric_depth(geometry)
    assert metric.dtype == np.float32 and np.isnan(metric[0, 0]) and np.isinf(metric[0, 1])
    again = da.DepthImage.from_metric_depth(metric, geometry).array()
    # Rounded toward the larger disparity: never farther than the input.
    assert (again[raw > 0] >= raw[raw > 0]).all() and (again[raw > 0] - raw[raw > 0] <= 1).all()
    # from_matcher shares the array when nothing changes.
    assert da.DepthImage.from_matcher(raw).data_address() == address(raw)
    assert da.DepthImage.from_matcher(raw, 0, 1.5).data_address() != address(raw)
