"""The models a controller and a plant share: Pinocchio's dynamics terms (:mod:`.dynamics`:
M, C, G, the regressor), nominal models by perturbation (:mod:`.uncertainty`), the friction
model (:mod:`.friction`, the plant's and FIDC's F0), a robot's configuration space
(:mod:`.joint_space`: integrate, difference, nq ≠ nv) and each joint's units (:mod:`.units`).

Owns: the mathematics of a model, with no notion of time stepping. May import: robot, registry,
validation, errors.
"""
