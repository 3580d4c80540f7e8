# Nominal mechanics of the two-cable SpiRob. The single source: spirob_description ships this
# file and the MuJoCo model, the physics reference and the J60 driver read it. Per-joint values taper from base
# to tip as base * beta^(-power * (i - 1)), the SpiRob design tool's scaling.
# Sources: the provenance table of src/spirob_description/README.md (published ranges); "untuned" = our choice.

joint_stiffness_base_nm_per_rad: 0.40  # joint 1; identified 0.23-0.83 N m/rad on a real robot
stiffness_taper_power: 2.0             # design tool: stiffness ~ 1/beta^2 per unit
adjacent_coupling_fraction: 0.10       # elastic layer couples neighbours: k_c = 0.1 min(k_i, k_i+1) (untuned)
joint_damping_base_nms_per_rad: 0.012  # joint 1; chosen for a damping ratio near 0.13 at the base
damping_taper_power: 1.0               # design tool: damping ~ 1/beta per unit
joint_frictionloss_base_nm: 0.002      # joint Coulomb friction at joint 1 (untuned; varied in friction_variation)
frictionloss_taper_power: 1.0
tendon_frictionloss_n: 0.2             # cable-hole friction on each tendon (untuned; varied in friction_variation)
q_ref_rad: 0.0                         # elastic reference configuration: printed straight
pretension_n: 0.5                      # minimum tension kept on each cable
tension_max_n: 40.0                    # published: up to 100 N design, ~110 N measured peak; we cap at 40 N
winch_radius_m: 0.015                  # J60 winch drum radius (untuned)
surface_friction: 0.2                  # link-surface sliding friction coefficient (untuned)
limit_margin_rad: 0.005                # physics reference: stiffening starts this far inside a joint limit (the
                                       # simulated limits are hard constraints 0.002 rad wide; 0.035 pushed joints
                                       # resting on a limit off it: one-step 1.5 mm instead of 0.25 mm)
limit_stiffness_gain: 30.0             # physics reference: extra stiffness (x k_i) at the limit
