"""Image buffers (sensor_msgs/Image fields, cv2 frames) to grey: encodings, row padding, and a
clear ImageError for every malformed buffer."""
import cv2
import numpy as np
import pytest

from spirob_hardware.camera import ImageError, image_to_gray
from spirob_hardware.camera.image import frame_to_gray

RNG = np.random.default_rng(0)
GRAY = RNG.integers(0, 256, (6, 5), dtype=np.uint8)
BGR = RNG.integers(0, 256, (6, 5, 3), dtype=np.uint8)


def test_mono8_with_row_padding_is_read_exactly():
    padded = np.zeros((6, 8), np.uint8)
    padded[:, :5] = GRAY
    np.testing.assert_array_equal(image_to_gray(padded.tobytes(), 5, 6, "mono8", 8), GRAY)


@pytest.mark.parametrize("encoding, image, code", [
    ("bgr8", BGR, cv2.COLOR_BGR2GRAY),
    ("rgb8", BGR[..., ::-1].copy(), cv2.COLOR_RGB2GRAY),
    ("bgra8", np.dstack([BGR, np.full((6, 5), 255, np.uint8)]), cv2.COLOR_BGRA2GRAY),
])
def test_colour_encodings_convert_like_opencv(encoding, image, code):
    gray = image_to_gray(image.tobytes(), 5, 6, encoding, image.shape[1] * image.shape[2])
    np.testing.assert_array_equal(gray, cv2.cvtColor(image, code))
    # rgb8 and bgr8 of the same picture give the same grey.
    np.testing.assert_array_equal(gray, cv2.cvtColor(BGR, cv2.COLOR_BGR2GRAY))


def test_mono16_keeps_the_high_byte():
    wide = (GRAY.astype(np.uint16) << 8) | 0x7F
    np.testing.assert_array_equal(image_to_gray(wide.astype("<u2").tobytes(), 5, 6, "mono16", 10), GRAY)
    np.testing.assert_array_equal(image_to_gray(wide.astype(">u2").tobytes(), 5, 6, "mono16", 10, True), GRAY)


@pytest.mark.parametrize("args, message", [
    ((GRAY.tobytes(), 5, 6, "yuv422", 5), "unsupported image encoding 'yuv422'"),
    ((GRAY.tobytes(), 5, 6, "mono8", 4), "step 4 is smaller than one mono8 row"),
    ((GRAY.tobytes()[:-1], 5, 6, "mono8", 5), "has 29 bytes"),
    ((b"", 0, 0, "mono8", 0), "size must be positive"),
    ((GRAY.tobytes(), 5, 6, "bgr8", 15), "needs 90"),
])
def test_malformed_buffers_raise_clear_errors(args, message):
    with pytest.raises(ImageError, match=message):
        image_to_gray(*args)


def test_capture_frames_become_grey():
    np.testing.assert_array_equal(frame_to_gray(BGR), cv2.cvtColor(BGR, cv2.COLOR_BGR2GRAY))
    np.testing.assert_array_equal(frame_to_gray(GRAY), GRAY)
    with pytest.raises(ImageError, match="uint8 image"):
        frame_to_gray(None)
    with pytest.raises(ImageError, match="2 channels"):
        frame_to_gray(np.zeros((4, 4, 2), np.uint8))
