# flow_online_reach_w32.yaml (the actuation file's members) with the generated increment measured
# from the physics reference (model.increment_base "reference"; see
# flow_online_reach_w32_geo1_from_reference.yaml). A trial. The rule, written before any score:
# go on to seed 4 and a bundle only if the mean of seeds 1 and 2 on dev + the third selection
# split (evaluation seed 0) is below the shipped members' 19.805 mm (19.02 and 20.59).
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_from_reference
model:
  increment_base: reference
