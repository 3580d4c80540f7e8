# flow_online_reach_w32_geo1.yaml (the friction file's members) with the generated increment
# measured from the physics reference (model.increment_base "reference": z = (q_{t+1} -
# q_phys_{t+1}) / sigma_Delta), not from the state. The friction stalls are states the model's
# own fastest curls lead to, where it steps at -0.44 to 0.08 rad/s of total bend while the
# reference, one step from the same states, still curls at 0.8-2.0 (data/README.md, "What the
# stalls are"): measured from the reference, the head learns the correction to the nominal
# dynamics, and off the training states a sample keeps the reference's motion unless the
# correction says otherwise. A trial. The rule, written before any score: go on to seed 6 and a
# bundle only if the mean of seeds 0 and 2 on dev + the third selection split (evaluation seed 0)
# is below the shipped members' 18.705 mm (18.80 and 18.61).
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_from_reference
model:
  increment_base: reference
