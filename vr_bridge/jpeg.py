"""Camera frames as JPEG (``sensor_msgs/CompressedImage`` with ``format = "jpeg"``).

Why JPEG: a 640x480 RGB frame is 900 kB raw and about 90 kB as JPEG; at 30 fps over the lab's
Wi-Fi only the latter keeps up. OpenCV is imported lazily (the command line loads without it).
"""

from __future__ import annotations

import numpy as np

from skeleton.errors import InputError


def encode_jpeg(image_rgb: np.ndarray, *, quality: int = 85) -> bytes:
    """JPEG bytes of an ``(H, W, 3)`` uint8 RGB image."""
    import cv2

    if image_rgb.ndim != 3 or image_rgb.shape[2] != 3 or image_rgb.dtype != np.uint8:
        raise InputError(
            f"camera image must be (H, W, 3) uint8, got {image_rgb.shape} {image_rgb.dtype}"
        )
    ok, buf = cv2.imencode(
        ".jpg", np.ascontiguousarray(image_rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    if not ok:
        raise InputError(f"JPEG encoding failed for an image of shape {image_rgb.shape}")
    return bytes(buf.tobytes())


def decode_jpeg(data: bytes) -> np.ndarray:
    import cv2

    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{len(data)} bytes are not a decodable JPEG image")
    return np.ascontiguousarray(img[:, :, ::-1])
