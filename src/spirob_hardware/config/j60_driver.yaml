# Parameters of `ros2 run spirob_hardware j60_driver_node` (lifecycle node; see j60_driver_node.py
# and spirob_hardware/j60/config.py). Tension limits and winch radius default to the description's
# nominal mechanics (config/mechanics.yaml); values here override them.
/**/j60_driver:
  ros__parameters:
    interface: virtual      # python-can interface: socketcan on the lab PC (ip link set can0 type can bitrate 1000000)
    channel: spirob_j60     # can0 on the lab PC
    bitrate: 1000000        # classic CAN 2.0A, 1 Mbit/s
    emulate: false          # true: run the J60 emulator in this process on the same virtual channel (stand-in, no hardware)
    motor_ids: [1, 2]       # CAN ids of the motors pulling tendon_1, tendon_2
    directions: [1, 1]      # +1 if positive motor torque pulls the tendon, -1 if mounted mirrored
    winch_radius_m: 0.015   # torque = direction * tension * radius
    pretension_n: 0.5       # minimum tension, always kept while active
    tension_max_n: 40.0     # maximum tension
    torque_max_nm: 0.6      # maximum motor torque (the tighter of the two limits applies)
    loop_rate_hz: 1000.0    # request/reply cycles per second for both motors (500..1000)
    reply_timeout_s: 0.003  # wait for replies per cycle (the vendor SDK waits 3 ms)
    missed_reply_limit: 20  # consecutive missed replies of one motor -> fault, both disabled
    command_timeout_s: 0.5  # tendon_command older than this -> ramp to pretension
    ramp_rate_n_per_s: 40.0 # slope of ramps to pretension (stale command, deactivate, shutdown)
    can_timeout_ms: 50      # motor-side watchdog (SET_CAN_TIMEOUT, 0 = off)
    status_poll_hz: 10.0    # GET_STATUS_WORD per motor (the control reply has no error flags)
    status_layout: sdk_be16 # sdk_be16: word = data[0] << 8 | data[1] (vendor SDK); first_byte: data[0]
    publish_rate_hz: 100.0  # tendon_state / tendon_command_applied rate (+ one per new command)
    diagnostics_rate_hz: 1.0
    autostart: false        # true: configure + activate at start; else `ros2 lifecycle set` (the launch file does it)
