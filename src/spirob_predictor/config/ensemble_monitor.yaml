# Parameters of `ros2 run spirob_predictor ensemble_monitor` (see nodes/ensemble_monitor_node.py).
/**/ensemble_monitor:
  ros__parameters:
    report_times_s: [1.0, 3.0, 5.0]   # horizon times whose tip region is logged
    level: 0.9                        # probability mass of the region
    link: -1                          # link index (-1 = tip)
    diagnostics_period_s: 1.0
