"""(5) process() and StereoMatcher.compute() release the GIL.

With the interpreter's switch interval raised to 100 s the main thread never hands the GIL over
by itself: a background Python thread then runs only while the main thread is inside a call that
releases it. The background thread counts its loop turns; turns made during process() or
compute() prove the release (with the GIL held they would be 0). No timing is asserted.
"""

import sys
import threading
import time

import numpy as np

import depthavoid as da
from support import CONFIG_DIR, python_pair


def turns_of_background_thread_during(call):
    counter = [0]
    started, stop = threading.Event(), threading.Event()

    def spin():
        started.set()
        while not stop.is_set():
            counter[0] += 1
            time.sleep(0.0001)  # releases the GIL, so the main thread can take it back

    old = sys.getswitchinterval()
    thread = threading.Thread(target=spin, daemon=True)
    sys.setswitchinterval(100.0)
    try:
        thread.start()
        started.wait()
        before = counter[0]
        call()
        during = counter[0] - before
    finally:
        stop.set()
        sys.setswitchinterval(old)
        thread.join()
    return during


def test_process_releases_the_gil(motorcycle):
    cfg = str(CONFIG_DIR / "motorcycle.yaml")
    mine = python_pair(motorcycle["left"], motorcycle["right"], motorcycle["calib"], cfg)
    avoider = da.ObstacleAvoider(mine["geometry"], da.read_config(cfg).avoider)
    left, depth = mine["left"], mine["depth"]
    avoider.process(left, depth)  # sized once

    def decide():
        # Frames for at least 0.2 s: a frame takes well under a millisecond, too short for the
        # background thread to be scheduled on a busy machine; held, the GIL gives 0 turns however
        # long this runs.
        t, end = 0, time.monotonic() + 0.2
        while t < 3 or time.monotonic() < end:
            avoider.process(left, depth, timestamp_s=float(t))
            t += 1

    assert turns_of_background_thread_during(decide) > 0


def test_compute_releases_the_gil(motorcycle):
    left, right = da.read_image(motorcycle["left"]), da.read_image(motorcycle["right"])
    matcher = da.StereoMatcher(da.read_middlebury_calibration(motorcycle["calib"]))
    assert turns_of_background_thread_during(lambda: matcher.compute(left, right)) > 0


def test_the_control_holds_the_gil():
    """The measurement itself: a pure-Python loop that never releases the GIL gives 0 turns."""

    def busy():
        x = 0
        for k in range(2_000_000):
            x += k
        return x

    assert turns_of_background_thread_during(busy) == 0


def test_two_avoiders_in_two_threads_decide_as_one_thread(pairs):
    cfg = str(CONFIG_DIR / "motorcycle.yaml")
    inputs = [python_pair(p["left"], p["right"], p["calib"], cfg) for p in pairs[:2]]
    expected = [m["decision"] for m in inputs]
    results = [[], []]
    errors = []

    def work(k):
        try:
            m = inputs[k]
            avoider = da.ObstacleAvoider(m["geometry"], m["avoider"].config)
            for _ in range(4):
                avoider.reset()
                results[k].append(avoider.process(m["left"], m["depth"]))
        except Exception as e:  # reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for k in range(2):
        assert len(results[k]) == 4
        for d in results[k]:
            assert d.source == expected[k].source
            np.testing.assert_array_equal(d.pixel, expected[k].pixel)
            np.testing.assert_array_equal(d.target_cam, expected[k].target_cam)
            assert d.counts == expected[k].counts


def test_one_avoider_shared_by_two_threads_is_serialised(motorcycle):
    """Two threads on one avoider: the lock runs the calls one after the other (no crash, and
    each call sees a consistent avoider)."""
    cfg = str(CONFIG_DIR / "motorcycle.yaml")
    m = python_pair(motorcycle["left"], motorcycle["right"], motorcycle["calib"], cfg)
    avoider = da.ObstacleAvoider(m["geometry"], m["avoider"].config)
    expected = m["decision"]
    out, errors = [], []

    def work():
        try:
            for _ in range(3):
                out.append(avoider.process(m["left"], m["depth"]))
        except Exception as e:
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert len(out) == 6
    # The avoider is intact: after a reset it decides the frame as a fresh one did.
    avoider.reset()
    again = avoider.process(m["left"], m["depth"])
    assert again.source == expected.source and again.counts == expected.counts
    np.testing.assert_array_equal(again.target_cam, expected.target_cam)
