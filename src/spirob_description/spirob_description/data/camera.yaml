# Fixed top-down camera calibration (planar similarity). The paper's setup: 1.1119 mm/pixel.
# The simulator renders exactly this camera; spirob_hardware's camera pipeline inverts it.
width_px: 640
height_px: 480
mm_per_px: 1.1119
yaw_rad: 1.5707963267948966   # base +x points down the image, so the curled robot fits 640 px across
origin_u_px: 319.5            # pixel of the base origin (joint 1)
origin_v_px: 55.0
marker_radius_m: 0.0022       # white marker discs on the links
rate_hz: 20.0
