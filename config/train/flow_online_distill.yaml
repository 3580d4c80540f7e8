# flow_online_stream.yaml plus few-step distillation (issue 10, point 3): after stage 1 the
# model, frozen, is the teacher; for 5 epochs and through stage 2 the shipped 2-Euler-step
# sampler is trained to land, from the same source draw and history, where the teacher's 40
# Euler steps land (train.distill_*), so that 2 evaluations per transition give 40-step quality.
base: flow_online_stream.yaml
name: flow_online_distill
train:
  distill_epochs: 5
  distill_weight: 1.0
  distill_teacher_steps: 40
