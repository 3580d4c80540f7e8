# Tiny diffusion model for tests and smoke runs: flow_tiny.yaml with the diffusion head; not for results.
base: flow_tiny.yaml
name: diffusion_tiny
model:
  type: diffusion
