# Tiny CVAE for tests and smoke runs: flow_tiny.yaml with the CVAE head; not for results.
base: flow_tiny.yaml
name: cvae_tiny
model:
  type: cvae
