# flow_online_stream.yaml with ONE velocity evaluation per transition, made to match 40 Euler
# steps by few-step distillation: after stage 1 the model, frozen, is the
# teacher; for 3 epochs and through stage 2 the 1-step sampler is trained to land, from the same
# source draw and history, where the teacher's 40 Euler steps land (train.distill_*). Stage-2
# rollouts and dev selection use the 1-step sampler the node runs.
base: flow_online_stream.yaml
name: flow_online_distill
sampling:
  steps: 1
train:
  rollout_sample_steps: 1
  val_sample_steps: 1
  distill_epochs: 3
  distill_weight: 1.0
  distill_teacher_steps: 40
