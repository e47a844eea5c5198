#!/usr/bin/env python3
"""Predict the keypoints of one object in a stereo pair and draw them (README, "From Python").

    examples/predict.py MODEL_DIR [--frame FOLDER/000001] [--center U V | --box X Y W H]
                        [--cad OBJECT.obj] [--overlay out.png]

Defaults: the public dataset's sample frame (tests/data/tod_sample) cropped at its labelled
keypoints' centroid. With OpenCV's Python bindings (python3-opencv) the images are read with them
and the keypoints drawn on the left image; without them the images are read as PNG by the module
and the keypoints printed.
"""
import argparse
import pathlib
import sys

import numpy as np

import keypose

try:
    import cv2
except ImportError:
    cv2 = None

SAMPLE = pathlib.Path(__file__).resolve().parent.parent / "tests/data/tod_sample/bottle_0/texture_5_pose_0"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", help="a keypose train folder (model.json, model.safetensors)")
    ap.add_argument("--frame", default=str(SAMPLE / "000001"), help="FOLDER/NNNNNN: NNNNNN_L.png, NNNNNN_R.png there")
    place = ap.add_mutually_exclusive_group()
    place.add_argument("--center", type=float, nargs=2, metavar=("U", "V"), help="object centre, left image px")
    place.add_argument("--box", type=float, nargs=4, metavar=("X", "Y", "W", "H"), help="object box, left image px")
    ap.add_argument("--cad", help="the object's CAD keypoint file (.obj): adds the 6D pose")
    ap.add_argument("--overlay", default="prediction.png", help="where to draw the keypoints (needs cv2)")
    args = ap.parse_args()

    frame = pathlib.Path(args.frame)
    folder, frame_id = frame.parent, frame.name
    sequence = keypose.read_sequence(folder, labels=False)
    frames = {f.id: f for f in sequence.frames}
    if frame_id not in frames:
        sys.exit(f"{folder} has no frame {frame_id} (it has {', '.join(frames)})")
    f = frames[frame_id]
    if cv2 is not None:
        left, right = cv2.imread(str(f.left_image)), cv2.imread(str(f.right_image))
    else:
        left, right = sequence.load_images(f)

    center = args.center
    if center is None and args.box is None and f.labelled:
        center = tuple(f.left.uvd[:, :2].mean(axis=0))  # the labelled keypoints' centroid
    predictor = keypose.Predictor(args.model, cad=args.cad)
    p = predictor.predict(left, right, sequence.camera, center=center, box=args.box)
    if p is None:
        print("no object found (give --center or --box)")
        return 3

    print(f"{predictor.num_keypoints} keypoints on {predictor.device} ({p.device_ms:.1f} ms):")
    for k, (uvd, xyz) in enumerate(zip(p.uvd, p.xyz)):
        print(f"  {k}: u {uvd[0]:7.1f}  v {uvd[1]:7.1f}  disparity {uvd[2]:6.2f}   "
              f"xyz ({xyz[0]:+.4f}, {xyz[1]:+.4f}, {xyz[2]:+.4f}) m")
    if p.pose is not None:
        print("pose (object to camera):\n" + np.array2string(p.pose, precision=4, suppress_small=True))
    if cv2 is None:
        print("(python3-opencv is not installed: nothing drawn)")
        return 0
    x, y, w, h = (int(round(v)) for v in p.crop)
    cv2.rectangle(left, (x, y), (x + w, y + h), (0, 220, 0), 2)
    for k, (u, v, _) in enumerate(p.uvd):
        cv2.circle(left, (int(round(u)), int(round(v))), 6, (0, 0, 255), 2, cv2.LINE_AA)
        cv2.putText(left, str(k), (int(round(u)) + 8, int(round(v)) - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    (0, 0, 255), 2, cv2.LINE_AA)
    if not cv2.imwrite(args.overlay, left):
        sys.exit(f"could not write {args.overlay}")
    print(f"overlay: {args.overlay}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except keypose.Error as e:
        sys.exit(f"error: {e}")
