"""Raw image buffers (sensor_msgs/Image fields or cv2 frames) -> 2-D uint8 grey images.

Duck-typed on the Image message's fields, so it needs no ROS import and also serves images
read from bags. Every mismatch (unknown encoding, data shorter than height x step, a step
smaller than a row) is an ImageError that says what was wrong, never a crash or a silent crop.
"""
from __future__ import annotations

from typing import Any

import cv2
import numpy as np

#: encoding -> (channels, bytes per channel, cv2 conversion to grey or None)
ENCODINGS: dict[str, tuple[int, int, int | None]] = {
    "mono8": (1, 1, None),
    "8UC1": (1, 1, None),
    "mono16": (1, 2, None),
    "bgr8": (3, 1, cv2.COLOR_BGR2GRAY),
    "rgb8": (3, 1, cv2.COLOR_RGB2GRAY),
    "bgra8": (4, 1, cv2.COLOR_BGRA2GRAY),
    "rgba8": (4, 1, cv2.COLOR_RGBA2GRAY),
}


class ImageError(ValueError):
    """An image buffer that does not describe a usable picture; says why."""


def image_to_gray(data: Any, width: int, height: int, encoding: str, step: int,
                  is_bigendian: bool = False) -> np.ndarray:
    """The image as a [height, width] uint8 array (a copy when converted, else a view)."""
    width, height, step = int(width), int(height), int(step)
    if encoding not in ENCODINGS:
        raise ImageError(f"unsupported image encoding {encoding!r}; supported: {sorted(ENCODINGS)}")
    channels, depth, conversion = ENCODINGS[encoding]
    if width <= 0 or height <= 0:
        raise ImageError(f"image size must be positive, got {width}x{height}")
    row_bytes = width * channels * depth
    if step < row_bytes:
        raise ImageError(f"image step {step} is smaller than one {encoding} row of {width} px ({row_bytes} bytes)")
    buffer = np.frombuffer(data, dtype=np.uint8)
    if buffer.size < step * height:
        raise ImageError(f"image data has {buffer.size} bytes, {width}x{height} {encoding} with step {step} "
                         f"needs {step * height}")
    rows = buffer[:step * height].reshape(height, step)[:, :row_bytes]
    if depth == 2:
        wide = rows.copy().view(">u2" if is_bigendian else "<u2").reshape(height, width)
        return (wide >> 8).astype(np.uint8)
    pixels = rows.reshape(height, width, channels) if channels > 1 else rows
    if conversion is None:
        return np.ascontiguousarray(pixels)
    return cv2.cvtColor(np.ascontiguousarray(pixels), conversion)


def frame_to_gray(frame: np.ndarray) -> np.ndarray:
    """A cv2.VideoCapture frame (BGR, BGRA or grey, uint8) as grey."""
    if frame is None or frame.dtype != np.uint8 or frame.ndim not in (2, 3):
        raise ImageError(f"camera frame must be a uint8 image, got "
                         f"{None if frame is None else (frame.shape, frame.dtype)}")
    if frame.ndim == 2:
        return frame
    conversions = {1: None, 3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY}
    if frame.shape[2] not in conversions:
        raise ImageError(f"camera frame has {frame.shape[2]} channels; expected 1, 3 or 4")
    conversion = conversions[frame.shape[2]]
    return frame[..., 0] if conversion is None else cv2.cvtColor(frame, conversion)
