# The paper-size Flow (flow.yaml) with its weights averaged, a longer stage 2 and selection on dev
# with the test's sampler (issue 13: "find and fix what gives Flow its seed spread").
# - flow.yaml's seed-0 dev 5-s ES swung 57 -> 151 -> 108 -> 85 mm between stage-1 validations
#   (actuation_disturbance): the 5-s behaviour of last-iterate weights is a draw. Here an
#   exponential moving average (time constant two epochs, restarted at stage 2) is what is
#   validated, selected and saved.
# - Stage 2 runs four epochs at H = 4 before two at H = 8, each validated.
# - Dev selection samples with 40 Euler steps, the test protocol's (flow.yaml: 10). With 10, this
#   config's seed 2 on actuation_disturbance kept an epoch that scored 31-40 mm on dev at 10 steps
#   (three evaluation seeds) and 58.0 at 40, and 61.9 on test (commit 34bcdb2).
base: flow.yaml
name: flow_ema
train:
  ema_epochs: 2.0
  rollout_windows: [4, 4, 4, 4, 8, 8]
  val_sample_steps: 40
