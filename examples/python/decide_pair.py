#!/usr/bin/env python3
"""The README's quick start from Python: one decision on a rectified stereo pair.

Reads the pair (cv2) and its calibration, matches it (depthavoid.StereoMatcher, SGBM), decides
(depthavoid.ObstacleAvoider), prints the decision as one JSON line (the layout of
`depthavoid pair`) and writes DIR/decision.json, the raw and filtered depth as PFM and the chain
picture DIR/chain.png (depthavoid.render_chain, the paper's Fig. 1).

    PYTHONPATH=build/python/python python3 examples/python/decide_pair.py --out out

Without arguments it uses the bundled Middlebury Motorcycle pair and examples/config/motorcycle.yaml,
as .ci/quickstart does. docs/python.md describes the module.
"""

import argparse
import json
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
MOTORCYCLE = ROOT / "examples" / "data" / "middlebury2014-motorcycle"

try:
    import cv2
    import numpy as np
except ImportError as e:
    sys.exit(f"decide_pair.py: error: {e} (this Python has no NumPy/OpenCV; on Debian: apt install "
             f"python3-numpy python3-opencv, and run it with that python3)")
try:
    import depthavoid as da
except ImportError as e:
    sys.exit(f"decide_pair.py: error: cannot import the depthavoid module ({e}); build it with "
             f"-DDEPTHAVOID_BUILD_PYTHON=ON and set PYTHONPATH to the build's python directory, "
             f"e.g. PYTHONPATH=build/python/python")


def vector(text, what):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(np.isfinite(v)):
        raise da.Error(f"depthavoid: {what} '{text}' is not three comma-separated finite numbers")
    return np.array(v)


def read_image(path):
    """An 8-bit image as the command reads it (cv2.IMREAD_UNCHANGED), with a clear error."""
    if not pathlib.Path(path).is_file():
        raise da.Error(f"depthavoid: cannot read image '{path}': no such file")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise da.Error(f"depthavoid: cannot read image '{path}': not a readable image")
    if image.dtype != np.uint8:
        raise da.Error(f"depthavoid: image '{path}' is not 8-bit ({image.dtype}); expected an 8-bit camera image")
    return image


def decide(args):
    config = da.read_config(args.config) if args.config else da.FileConfig()
    left, right = read_image(args.left), read_image(args.right)
    if left.shape[:2] != right.shape[:2]:
        raise da.Error(f"depthavoid: the left image is {left.shape[1]}x{left.shape[0]} but the right image is "
                       f"{right.shape[1]}x{right.shape[0]}")
    calib = da.load_calibration(args.calib, (left.shape[1], left.shape[0]))
    if calib.rectifier is not None:  # an OpenCV stereo calibration of a raw rig
        left, right = calib.rectifier.rectify(left, right)
    if not args.skip_rectification_check:
        da.check_rectified_pair(left, right)

    matcher = da.StereoMatcher(calib.geometry, config.matcher)
    t0 = time.perf_counter()
    depth = matcher.compute(left, right)  # a DepthImage: int16, d = 16 * disparity
    matching_us = round((time.perf_counter() - t0) * 1e6, 3)

    # The matcher's blind columns count as unseen, as in `depthavoid pair`.
    avoider = da.ObstacleAvoider(calib.geometry, da.with_matcher(config.avoider, matcher))
    decision = avoider.process(
        left, depth,
        v_cam=vector(args.velocity, "--velocity") if args.velocity else None,
        goal_direction_cam=vector(args.goal, "--goal") if args.goal else None,
        goal_distance_m=args.goal_distance)
    return decision, matching_us, left, depth, avoider


def write_outputs(out, summary, left, depth, avoider, decision):
    out = pathlib.Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise da.Error(f"depthavoid: cannot create output directory '{out}': {e.strerror}")
    chain = da.render_chain(left, depth, avoider, decision)  # BGR uint8, as cv2 wants it
    (out / "decision.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    da.write_pfm(str(out / "depth_raw.pfm"), depth.to_disparity())
    da.write_pfm(str(out / "depth_filtered.pfm"), avoider.filtered_depth().to_disparity())
    if not cv2.imwrite(str(out / "chain.png"), chain):
        raise da.Error(f"depthavoid: writing '{out / 'chain.png'}' failed")
    return out / "chain.png"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--left", default=str(MOTORCYCLE / "left.png"), help="rectified left image")
    parser.add_argument("--right", default=str(MOTORCYCLE / "right.png"), help="rectified right image")
    parser.add_argument("--calib", default=str(MOTORCYCLE / "calib.txt"),
                        help="Middlebury calib.txt, OpenCV stereo YAML/XML or depthavoid geometry YAML")
    parser.add_argument("--config", default=str(ROOT / "examples" / "config" / "motorcycle.yaml"),
                        help="YAML config as `depthavoid config` prints it ('' for the defaults)")
    parser.add_argument("--out", default="out", help="directory for decision.json, the depth PFMs and chain.png")
    parser.add_argument("--velocity", help="velocity in the camera frame, m/s: X,Y,Z")
    parser.add_argument("--goal", help="goal direction in the camera frame: X,Y,Z")
    parser.add_argument("--goal-distance", type=float, help="m from the camera to the goal (needs --goal)")
    parser.add_argument("--skip-rectification-check", action="store_true")
    args = parser.parse_args(argv)
    try:
        decision, matching_us, left, depth, avoider = decide(args)
        summary = decision.to_dict(matching_us)
        picture = write_outputs(args.out, summary, left, depth, avoider, decision)
    except da.Error as e:  # the library's message, as the command prints it
        print(f"decide_pair.py: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(summary, sort_keys=True, separators=(",", ":")))
    target = "hover, yaw " + decision.yaw_hint.name if decision.hover else (
        f"pixel ({decision.pixel[0]:.1f}, {decision.pixel[1]:.1f}), target "
        f"[{', '.join(f'{v:.3f}' for v in decision.target_vehicle)}] m")
    print(f"decision: {decision.source.name}: {target}; free {decision.free_distance_m:.2f} m of "
          f"tau {decision.decision_distance_m:.2f} m", file=sys.stderr)
    print(f"picture: {picture.resolve()}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
