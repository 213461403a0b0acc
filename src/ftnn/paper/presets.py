"""Liu & Zhang (2013) presets: the Section 5.1 simulation and the Section 5.2 experiment setting.

What the paper gives is used as given (arm, p1..p4, friction, reference, q(0), disturbance, Γ, α,
K1, K2, FIDC gains). What it does not give is chosen here, once, and documented in
``docs/reproduction.md``: see :data:`CHOICES`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..scenario import Scenario

#: The paper's NNFTC parameters (Section 5.1) and our choices for what it leaves out, as
#: printed: the network on x = [e; ė] (eq. 26).
NNFTC_PARAMS: dict[str, Any] = {
    "gamma": 100.0,  # Γ (paper)
    "alpha": 0.8,  # α (paper)
    "k1": 50.0,  # K1 = diag(50, 50) (paper)
    "k2": 50.0,  # K2 = diag(50, 50) (paper)
    "delta": 0.01,  # the lost "= 0.01" symbol, read as the boundary layer δ of Remark 6
    # Not in the paper (our choice, docs/reproduction.md): K3 = 1 rad/s², eq. (39) read as
    # z/(‖z‖ + δ), and 5 wide Gaussians on the raw input x = [e; ė], centres on the diagonal
    # at -1, -0.5, 0, 0.5, 1, width σ = 10 (the layout common in this literature).
    "k3": 1.0,
    "lam": 1e-4,  # λ = Δ of eq. (24): equal, so that φ̇ is continuous
    "Delta": 1e-4,
    "boundary": "paper",
    "network": "paper",
    # the paper's law has no friction term (friction is part of ρ, eq. 43): no feed-forward
    "friction_feedforward": False,
}

#: The state-input reading: everything as in :data:`NNFTC_PARAMS` but the network, on
#: x = [q; q̇] with the full 5⁴ grid of Gaussians tiling the range the reference sweeps
#: (σ = the grid spacing; ``ftnn.controllers.nnftc``, network ``"state-grid"``).
NNFTC_STATE_PARAMS: dict[str, Any] = {**NNFTC_PARAMS, "network": "state-grid"}

#: NNFTC parameters that FTC (the same law without the network) does not have.
NETWORK_KEYS = ("gamma", "nodes", "span", "widths", "centers", "layout", "input", "leakage",
                "boundary", "network")

#: FIDC (Su & Zheng), eq. (52), as in the paper; F0 is the estimated arm's friction.
FIDC_PARAMS: dict[str, Any] = {"kp": 1000.0, "kd": 500.0, "alpha1": 0.7}

#: The runs of the reproduction: label → (controller, its parameters). "nnftc" is the printed
#: reading, "nnftc-state" the state-input one; any other registered controller name runs with
#: its own defaults.
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "nnftc": ("nnftc", NNFTC_PARAMS),
    "nnftc-state": ("nnftc", NNFTC_STATE_PARAMS),
    "ftc": ("ftc", {k: v for k, v in NNFTC_PARAMS.items() if k not in NETWORK_KEYS}),
    "fidc": ("fidc", FIDC_PARAMS),
}

#: The measurement model of the Section 5.2 setting (the paper's hardware gives none): a 17-bit
#: absolute encoder on each joint (2π/2¹⁷ ≈ 4.8e-5 rad), the velocity as the backward difference
#: of its readings (what a drive without a tachometer gives) and one control period of
#: computation delay (read the encoders, compute, write the torque at the next tick).
EXPERIMENT_SENSORS: dict[str, Any] = {"encoder_resolution": 2 * np.pi / 2**17,
                                      "velocity": "difference", "delay_steps": 1}

#: The choices the paper leaves open, as used by the presets (documented in docs/reproduction.md).
CHOICES: dict[str, str] = {
    "control_dt": "0.1 ms for Section 5.1 (FIDC's paper gains are unstable under a 1 ms hold); "
                  "2 ms for Section 5.2 as the paper states",
    "physics_dt": "0.1 ms RK4",
    "sample sums": "taken at 1 ms sampling (Table 1's magnitudes are ~1000x the integrals)",
    "initial velocity": "q̇(0) = 0",
    "nnftc K3, λ, Δ": "K3 = 1 rad/s², λ = Δ = 1e-4 rad (see ftnn.controllers.ftc)",
    "RBF layout (printed reading)": "5 nodes, centres -1..1 on the diagonal of the raw [e; ė] "
                                    "space, σ = 10",
    "RBF layout (state-input reading)": "x = [q; q̇], 5⁴ grid over the reference's range "
                                        "(±1.1 rad, ±1.1·2π rad/s), σ = the spacing",
    "'= 0.01'": "read as δ, the boundary layer of eq. (39), read as z/(‖z‖ + δ)",
    "FIDC F0": "the estimated arm's viscous + Coulomb friction",
    "NNFTC friction": "none in the law: friction is part of the uncertainty ρ (eq. 43)",
    "Section 5.2 sensing": "17-bit encoder (4.8e-5 rad), backward-difference velocity, one "
                           "period of computation delay (EXPERIMENT_SENSORS)",
}

#: Table 1 as printed: (controller, joint) → (IAE, ITAE, ISV [10⁴ V²]).
PAPER_TABLE1: dict[tuple[str, int], tuple[float, float, float]] = {
    ("nnftc", 1): (4.3674, 0.9415, 1.958),
    ("fidc", 1): (14.2281, 8.9317, 15.223),
    ("nnftc", 2): (1.6020, 1.3855, 0.296),
    ("fidc", 2): (4.5272, 9.8730, 4.447),
}


def scenario(controller: str, *, experiment: bool = False, **changes: Any) -> Scenario:
    """The paper's setting for ``controller``: a label of :data:`VARIANTS` or a controller name.

    Section 5.1 (default): the actual two-link arm with its friction, the estimated arm as the
    nominal model, ``q_d = sin 2πt``, ``q(0) = [0.2, 0.2]``, ``τd = [0.2, 0.1] sin 10t``, 5 s.
    ``experiment=True``: Section 5.2, ``q_d = sin πt``, 2 ms control period, no external
    disturbance (the paper's uncertainties there are the model error and the friction), and
    the controller sees the arm through :data:`EXPERIMENT_SENSORS` (``sensors={}``: exactly).
    ``changes`` override Scenario fields; ``controller_params`` entries are merged.
    """
    name, params = VARIANTS.get(controller, (controller, {}))
    params = {**params, **changes.pop("controller_params", {})}
    base = Scenario(
        robot="two_link_planar",
        nominal_urdf="two_link_planar_estimated",
        perturb=0.0,  # the paper's nominal model is the estimated URDF itself
        controller=name,
        controller_params=params,
        duration=5.0,
        control_dt=2e-3 if experiment else 1e-4,
        physics_dt=1e-4,
        friction="urdf",
        nominal_friction="nominal_urdf" if name == "fidc" else "none",
        disturbance={"type": "none"} if experiment else
        {"type": "sine", "amplitude": [0.2, 0.1], "omega": 10.0},
        reference={"type": "sinusoid", "amplitude": 1.0, "omega": np.pi if experiment else
                   2 * np.pi, "offset": [0.0, 0.0]},
        initial_offset=0.2,
        blend=0.0,  # the paper's step from q(0) = [0.2, 0.2], not the library's blended start
        sensors=EXPERIMENT_SENSORS if experiment else {},
    )
    return base.replace(**changes)
