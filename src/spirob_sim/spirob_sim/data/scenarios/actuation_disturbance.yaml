# Scenario "actuation disturbances" (paper, Simulation): fixed (nominal) mechanics, curled
# initial configuration, both applied tensions perturbed by small temporally correlated
# disturbances generated from Gaussian noise (an Ornstein-Uhlenbeck process per cable).
# The bags record the nominal command only.
description: nominal mechanics, curled start, unrecorded correlated tension disturbances; uncurl_recurl
profiles: [uncurl_recurl]
duration_s: 6.0
sample_rate_hz: 60.0
substeps: 16
q0_rad: 0.0
settle_s: 3.0           # settle under the profile's first command (tendon 1 pulled): the curled start
friction: null
disturbance:
  sigma_n: 0.15
  correlation_time_s: 0.4
