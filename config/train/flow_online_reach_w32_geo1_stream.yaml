# flow_online_reach_w32_geo1.yaml (the friction file's members) with the streaming history encoder
# (model.history_encoder: stream, as flow_online_stream.yaml): the GRU state is carried through a
# rollout instead of re-encoding the last 0.5-s window at every transition. The friction stalls
# (data/README.md, "What the stalls are") come from rollouts whose own too-fast early curls lead to
# windows (distal joints near their limit, middle joints low) that no record shows, where the model
# leaves the physics reference; a state carried from the recorded history on may keep the curl's
# course where a re-read window does not. On the older recipe the streaming encoder tied on dev and
# lost held-out (data/README.md), so this is a long shot. A trial, 2026-12-23.
# The rule, written before any score: the friction trials' rule, seeds 0 and 2 on dev + the third
# split (evaluation seed 0, at their own sampling) below the shipped members' 18.705 mm together;
# if so, seed 6 and the bundle of 0, 2, 6 (spirob-ensemble --bf16 --weights 3,3,1) replaces the file
# only if lower than it on both selection splits (evaluation seeds 0-2).
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_stream
model:
  history_encoder: stream
# Seed 0: 22.09 mm (dev 25.82 / third split 20.23, D 0.56 / 0.85), seed 2: 22.28 (27.75 / 19.54, D
# 0.45 / 0.58); 11.8-11.9 min a member, two side by side: the pair 22.19 against 18.705, no go. The
# streamed state all but removes the stalls (stalled_samples.py, third split / dev curl: 3 / 0 and
# 0 / 0 of 256), but its rollouts curl too fast by 1 s (total bend 6.3-6.9 against the record's
# 5.2-5.4 rad) and too narrowly.
