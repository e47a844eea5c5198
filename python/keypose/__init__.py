"""KeyPose: 3D keypoints of transparent objects from stereo, on any Vulkan device.

    import cv2, keypose
    predictor = keypose.Predictor("runs/bottle", cad="bottle_0.obj")
    camera = keypose.Camera.from_pbtxt("data_params.pbtxt")
    p = predictor.predict(cv2.imread("000001_L.png"), cv2.imread("000001_R.png"), camera, center=(420, 440))
    p.xyz          # Kx3, metres, left camera frame
    p.pose         # 4x4 object-to-camera (with cad=)

Images are HxWx3 uint8 NumPy arrays in OpenCV's BGR order (Predictor(rgb=True) for RGB); they are
not copied where their layout allows. Problems with files, models and devices raise keypose.Error
with the command-line tool's message.
"""

from ._keypose import (
    Camera,
    Dataset,
    Device,
    Error,
    Frame,
    Prediction,
    Predictor,
    Sequence,
    View,
    __version__,
    devices,
    read_dataset,
    read_sequence,
)

__all__ = [
    "Camera",
    "Dataset",
    "Device",
    "Error",
    "Frame",
    "Prediction",
    "Predictor",
    "Sequence",
    "View",
    "__version__",
    "devices",
    "read_dataset",
    "read_sequence",
]
