# flow_online_reach_w32.yaml with 8 samples per recorded history in each stage-2 rollout Energy
# Score instead of 4, over 16 histories a step instead of 32 (the same 128 rollouts, the same
# cost). The actuation members are under-dispersed (D about 0.5 on the selection splits): a
# spread term estimated from 8 samples a history is less noisy than from 4. A trial on
# actuation_disturbance; not shipped unless dev and the third split say so.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_k8
train:
  rollout_samples: 8
  rollout_batch: 16
