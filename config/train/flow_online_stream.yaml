# The online Flow predictor with a streaming history encoder: its GRU state is carried through
# a rollout (one GRU step per transition instead of re-encoding the 30-sample window every
# transition) and stage 1 trains it on the histories a rollout gives it (the window
# plus up to 300 appended samples, train.stream_history_steps). Everything else as flow_online.yaml.
base: flow_online.yaml
name: flow_online_stream
model:
  history_encoder: stream
