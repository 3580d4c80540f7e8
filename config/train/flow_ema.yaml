# The paper-size Flow (flow.yaml) with its weights averaged and a longer stage 2 (issue 13: "find
# and fix what gives Flow its seed spread"). flow.yaml's seed-0 dev 5-s ES swung 57 -> 151 -> 108
# -> 85 mm between stage-1 validations (actuation_disturbance), and one stage-2 epoch at H = 4
# took it to 29; its H = 8 epoch took it back up to 66. So the 5-s behaviour of last-iterate
# weights is a draw, and stage 2 is what makes the recursive use work. Here an exponential
# moving average (time constant two epochs, restarted at stage 2) is what is validated, selected
# and saved, and stage 2 runs four epochs at H = 4 before two at H = 8, each selected on dev.
base: flow.yaml
name: flow_ema
train:
  ema_epochs: 2.0
  rollout_windows: [4, 4, 4, 4, 8, 8]
