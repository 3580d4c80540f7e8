# flow_ema.yaml with its parameters moved from the velocity field to the condition encoder
# (issue 10: the paper-size Flow at 40 Euler steps in 4.94 s). At 40 Euler steps per transition
# the head runs 40 times for every condition-encoder pass: with head_hidden 384 it is 2.4 of the
# 64 x 300 ensemble's 0.89 TFLOP, more than a one-thread fp32 matmul can do in the goal's time.
# A 192-wide head with a wider condition MLP keeps the paper's size (about 2.2 M parameters) at
# 0.38 TFLOP per ensemble. Everything else as flow_ema.yaml.
base: flow_ema.yaml
name: flow_ema_head192
model:
  head_hidden: 192
  cond_hidden: 848          # 2,201,943 parameters (flow_ema.yaml: 2,201,751)
