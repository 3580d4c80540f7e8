# Parameters of `ros2 run spirob_hardware camera_node` (see camera_node.py and
# spirob_hardware/camera/config.py, where every pipeline setting is documented).
/**/camera_node:
  ros__parameters:
    calibration_file: ""       # camera calibration YAML; "" = spirob_description's config (1.1119 mm/px, pose)
    device: ""                 # cv2.VideoCapture index ("0") or video file; "" = subscribe to camera/image_raw
    start_delay_s: 0.0         # device only: wait before grabbing (lets subscribers connect)
    rate_hz: 20.0              # camera rate: device grab rate; faster image topics are decimated to it
    image_queue_depth: 30      # images held while one is processed (1.5 s at 20 Hz): none lost under load
    image_reliability: best_effort  # sensor-data QoS, what camera drivers publish; "reliable" for the sim's camera
    initial_q: []              # known start configuration (23 rad); [] = acquire the chain from the image
    frame_id: spirob_base
    diagnostics_period_s: 1.0
    detector:
      tophat_kernel_px: 9      # wider than a blurred marker, narrower than a link
      min_contrast: 40.0       # grey levels above the local background
      relative_threshold: 0.4  # fraction of the brightest marker's contrast
      min_area_fraction: 0.25  # blob area relative to the nominal disc (pi r^2)
      max_area_fraction: 4.0
      max_elongation: 2.2
      window_margin_px: 1.5    # centroid window: marker radius plus this (px)
      centroid_floor_fraction: 0.3  # pixels below this fraction of the blob's peak carry no weight
    tracker:
      gate_px: 12.0            # first match against the extrapolated previous pose
      refine_gate_px: 3.0      # second match against the fitted pose (outliers beyond)
      min_valid_markers: 8
      max_residual_px: 1.5     # worse fit: tracking lost, re-acquire from the base
      extrapolate: true
      max_detections: 60
    reconstructor:
      marker_sigma_px: 0.3
      smoothness_weight: 10.0   # joints without their own marker follow their neighbours
      temporal_weight: 0.05
      max_iterations: 12
      tolerance_rad: 1.0e-4
      acquire_iterations: 60
