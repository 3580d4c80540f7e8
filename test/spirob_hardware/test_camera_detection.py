"""Marker detection on synthetic frames with known centroids: sub-pixel accuracy, robustness to
noise, blur and partial occlusion, rejection of blobs that are not markers, empty/garbage frames."""
import cv2
import numpy as np
import pytest

from spirob_hardware.camera import DetectorConfig, MarkerDetector
from spirob_hardware.camera.synthetic import SyntheticCamera, SyntheticStyle

CURLED = np.linspace(0.45, 0.2, 23)


def detector(camera):
    cal = camera.calibration
    return MarkerDetector(cal.marker_radius_m / cal.m_per_px)


def match(found, truth):
    """Distance from each true centroid to its nearest detection (px)."""
    return np.linalg.norm(truth[:, None] - found[None], axis=-1).min(axis=1)


@pytest.mark.parametrize("style, max_px, rms_px", [
    (SyntheticStyle(blur_sigma_px=0.0, noise_sigma=0.0), 0.15, 0.06),
    (SyntheticStyle(blur_sigma_px=0.6, noise_sigma=3.0), 0.2, 0.08),
    (SyntheticStyle(blur_sigma_px=1.2, noise_sigma=8.0), 0.5, 0.2),
], ids=["clean", "nominal", "blurred_noisy"])
def test_centroids_are_sub_pixel_accurate(style, max_px, rms_px):
    camera = SyntheticCamera(style=style)
    rng = np.random.default_rng(1)
    errors = []
    for q in (np.zeros(23), CURLED, -CURLED, rng.uniform(-0.3, 0.3, 23)):
        found = detector(camera).detect(camera.render(q, rng=rng))
        truth = camera.marker_pixels(q)
        assert len(found) == 18
        errors.append(match(found.uv, truth))
    errors = np.concatenate(errors)
    # A binary centroid of a 2 px disc is off by up to about half a pixel; the weighted one is not.
    assert errors.max() < max_px, errors.max()
    assert np.sqrt(np.mean(errors ** 2)) < rms_px


def test_subpixel_shift_is_followed():
    camera = SyntheticCamera(style=SyntheticStyle(blur_sigma_px=0.5, noise_sigma=0.0))
    det = detector(camera)
    q = np.full(23, 0.1)
    base = det.detect(camera.render(q)).uv
    # Move the whole robot by 0.3 px along u through the calibration's origin.
    shifted_cal = camera.calibration.__class__(**{**camera.calibration.to_dict(),
                                                  "origin_u_px": camera.calibration.origin_u_px + 0.3})
    moved = det.detect(SyntheticCamera(shifted_cal, style=camera.style).render(q)).uv
    order = np.argsort(base[:, 1])
    shift = moved[np.argsort(moved[:, 1])] - base[order]
    np.testing.assert_allclose(shift[:, 0], 0.3, atol=0.05)
    np.testing.assert_allclose(shift[:, 1], 0.0, atol=0.05)


def test_half_covered_markers_are_found_near_their_centre_and_hidden_ones_are_absent():
    camera = SyntheticCamera()
    found = detector(camera).detect(camera.render(CURLED, hidden=(2, 9, 16), half_covered=(5, 12),
                                                  rng=np.random.default_rng(2)))
    truth = camera.marker_pixels(CURLED)
    visible = [k for k in range(18) if k not in (2, 9, 16)]
    assert len(found) == len(visible)
    errors = match(found.uv, truth[visible])
    assert errors.max() < 1.5  # half a disc: the centroid moves towards the visible half
    assert np.sort(errors)[-3] < 0.35  # the fully visible ones stay accurate


def test_blobs_of_implausible_size_or_shape_are_rejected():
    camera = SyntheticCamera(style=SyntheticStyle(noise_sigma=0.0))
    q = np.zeros(23)
    image = camera.render(q)
    cv2.circle(image, (100, 300), 6, 235, -1)  # a reflection: far too large
    cv2.line(image, (500, 100), (520, 100), 235, 2)  # a thin bright edge: far too elongated
    image[400, 50] = 255  # one hot pixel: far too small
    found = detector(camera).detect(image)
    assert len(found) == 18
    assert found.rejected >= 3
    assert match(camera.marker_pixels(q), found.uv).max() < 0.35


def test_empty_and_garbage_frames_give_no_markers_without_crashing():
    camera = SyntheticCamera()
    det = detector(camera)
    rng = np.random.default_rng(3)
    assert len(det.detect(np.zeros((480, 640), np.uint8))) == 0
    assert len(det.detect(np.full((480, 640), 255, np.uint8))) == 0
    garbage = rng.integers(0, 256, (480, 640), dtype=np.uint8)
    found = det.detect(garbage)
    assert len(found) < 60 or found.rejected > 0  # whatever it finds, it does not crash
    with pytest.raises(ValueError, match="2-D uint8"):
        det.detect(np.zeros((480, 640, 3), np.uint8))


def test_detector_settings_are_checked():
    with pytest.raises(ValueError, match="tophat_kernel_px must be odd"):
        DetectorConfig(tophat_kernel_px=8)
    with pytest.raises(ValueError, match="min_area_fraction 5.0"):
        DetectorConfig(min_area_fraction=5.0, max_area_fraction=4.0)
    with pytest.raises(ValueError, match="too small for markers of radius 6.00"):
        MarkerDetector(6.0, DetectorConfig(tophat_kernel_px=9))
