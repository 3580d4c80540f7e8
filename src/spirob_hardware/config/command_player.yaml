# Parameters of `ros2 run spirob_hardware command_player` (see command_player.py).
/**/command_player:
  ros__parameters:
    profile: curl          # a spirob_description profile: curl, curl_chirp, uncurl_recurl, hw_train_1..3, hw_test_1..2
    csv: ""                # or a CSV file (header t,tension_1,tension_2); replaces the profile when set
    rate_hz: 60.0          # command rate; also the plan's point spacing
    plan_rate_hz: 10.0     # plan (tendon_command_plan) rate
    horizon_s: 5.0         # how far ahead the plan reaches
    loop: false            # restart at the end instead of holding the last value
    start_delay_s: 1.0     # hold the first value this long (lets subscribers connect)
    wait_for_subscribers: 0 # start (clock, hold, profile) once this many subscriptions matched tendon_command
