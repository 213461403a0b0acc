"""The default demonstration reference, made one the robot's actuators can perform.

:func:`ftnn.references.trajectories.default_reference` is a sinusoid about the mid-range
configuration that respects the joint ranges and velocity limits. Where the URDF gives effort
limits, :func:`performable_sinusoid` also checks the torque that sinusoid needs on the robot's
own model with the plant's friction, ``τ_ff = M q̈d + C q̇d + G + f(q̇d)`` over one period,
against :data:`EFFORT_SHARE` of each limit (the rest is left to the model error and the
feedback). If it passes, smaller amplitudes are tried (down to a tenth), the largest first, and
for each the centre at mid-range and then moved along two walks (steps of a quarter): towards the
nearest posture where gravity alone takes at most :data:`GRAVITY_SHARE` of each limit
(:func:`light_configuration`, which moves only the joints that relieve an overloaded one: an arm
held out at mid-range is lowered towards hanging, a humanoid held fixed at the pelvis stops
leaning on its waist), then towards the posture of least gravity load
(:func:`least_load_configuration`, which relieves every joint: a head whose Coulomb friction
takes a third of its limit). A walk stops where the inertia leaves a factor
:data:`INERTIA_FACTOR` of the mid-range one (where the gains in torque units are made). The
first sinusoid that fits is taken, and its ``note`` says what was changed. When none fits, the
one needing the least is taken with the amplitude of each joint still overloaded halved
(:func:`halve_overloaded`), and the note says what it needs; where gravity alone passes a limit
at the lightest posture found, ``weight`` says so (:func:`unheld_weight`): that robot cannot hold
itself within its limits, and no default run of it can.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..model.units import coordinate_units

if TYPE_CHECKING:
    from ..model.friction import Friction
    from ..robot import Robot

#: The share of each URDF effort limit the default reference's own feedforward may use.
EFFORT_SHARE = 0.6
#: Amplitude factors tried, largest first, and fractions of the way from the mid-range centre
#: to :func:`light_configuration`.
AMPLITUDE_FACTORS = (1.0, 0.5, 0.25, 0.1)
CENTRE_STEPS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Instants per period at which the feedforward is evaluated.
SAMPLES = 64


def feedforward_ratio(robot: Robot, amplitude: np.ndarray, omega: float, centre: np.ndarray,
                      friction: Friction | None = None) -> np.ndarray:
    """``max_t |τ_ff,i| / limit_i`` (nv,) over one period of ``centre + amplitude sin(ω t)`` on
    the robot's model, with ``friction``'s torque (the plant's; None: none), 0 where the URDF
    gives no limit.
    """
    omega = float(omega) or 1.0
    t = np.linspace(0.0, 2 * np.pi / omega, SAMPLES, endpoint=False)[:, None]
    s, c = np.sin(omega * t), np.cos(omega * t)
    q, v, a = centre + amplitude * s, amplitude * omega * c, -amplitude * omega**2 * s
    limit = np.array(robot.effort_limit, dtype=float)
    has = np.isfinite(limit) & (limit > 0)
    peak = peak_torque(robot.model, robot, q, v, a, friction)
    return np.where(has, peak / np.where(has, limit, 1.0), 0.0)


def peak_torque(model: pin.Model, robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                friction: Friction | None = None) -> np.ndarray:
    """``max_k |M q̈_k + C q̇_k + G + F(q̇_k)|`` (nv,) [N·m] of ``model`` over the samples
    ``q, v, a`` (K, nv) in the robot's joint coordinates; ``F``: ``friction``'s torque (None:
    rigid body only).
    """
    data = model.createData()
    peak = np.zeros(model.nv)
    for qi, vi, ai in zip(q, v, a):
        tau = pin.rnea(model, data, robot.configuration(qi), vi, ai)
        if friction is not None:
            tau = tau + friction.torque(vi)
        np.maximum(peak, np.abs(tau), out=peak)
    return peak


def _search_box(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lo, hi, scale)`` of the posture searches, each (nv,): the joint ranges with a tenth of
    each to spare, and ``1/limit`` per joint (0 where the URDF gives no effort limit).
    """
    lo, hi = robot.joint_limits()
    width = hi - lo
    margin = np.where(np.isfinite(width), 0.1 * width, 0.0)
    limit = np.array(robot.effort_limit, dtype=float)
    scale = np.where(np.isfinite(limit) & (limit > 0), 1.0 / np.where(limit > 0, limit, 1.0), 0.0)
    return lo + margin, hi - margin, scale


#: The share of each URDF effort limit the centre's gravity alone may take: two thirds of
#: :data:`EFFORT_SHARE`, the rest of that budget left to the sinusoid's own motion.
GRAVITY_SHARE = 0.4
#: The gravity shares :func:`performable_sinusoid` walks the centre towards, in turn: the nearest
#: posture where gravity takes at most :data:`GRAVITY_SHARE`, then the least loaded one found.
GRAVITY_TARGETS = (GRAVITY_SHARE, 0.0)
#: Gauss–Newton iterations of :func:`light_configuration`, its largest step per joint [rad or m]
#: and the halvings of a step that does not lower the excess before the search stops.
LIGHT_ITERATIONS, LIGHT_STEP, LIGHT_HALVINGS = 60, 0.2, 8


def gravity_ratio(robot: Robot, x: np.ndarray) -> np.ndarray:
    """``G_i(x) / limit_i`` (nv,), signed, at joint coordinates ``x`` (nv,) on the robot's model;
    0 where the URDF gives no effort limit.
    """
    limit = np.array(robot.effort_limit, dtype=float)
    has = np.isfinite(limit) & (limit > 0)
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), robot.configuration(x))
    return np.where(has, g / np.where(has, limit, 1.0), 0.0)


def light_configuration(robot: Robot, share: float = GRAVITY_SHARE) -> np.ndarray:
    """Joint coordinates (nv,) near mid-range where the robot's weight takes at most ``share`` of
    each effort limit, or as little beyond it as the search finds.

    The excess ``r_i = g_i − clip(g_i, −share, share)`` of ``g_i = G_i(q)/limit_i`` is driven to
    zero by Gauss–Newton steps of least norm from the mid-range configuration,
    ``Δq = −Jᵀ (J Jᵀ + μ I)⁻¹ r`` over the joints in excess (``J = ∂g/∂q`` of those rows), so that
    only the joints that lift the overloaded ones move, and no further than needed: an arm held
    out at mid-range is lowered towards hanging, its elbow and wrist left nearly where they are.
    Each step is at most :data:`LIGHT_STEP` per joint, kept inside the joint ranges with a tenth
    of each range to spare, and halved (up to :data:`LIGHT_HALVINGS` times) until it lowers
    ``Σ r_i²``; the search stops where no step does. A joint whose gravity load does not depend
    on the posture (one carrying the whole robot on a fixed base) stays in excess. Where no
    Gauss–Newton step lowers it (a stationary point of the load: an arm held level at the top of
    its ``cos q``), the best single-joint move of ±:data:`LIGHT_STEP` is taken instead.
    """
    model, data = robot.model, robot.model.createData()
    lo, hi, scale = _search_box(robot)

    def excess(x: np.ndarray) -> np.ndarray:
        g = scale * pin.computeGeneralizedGravity(model, data, robot.configuration(x))
        return g - np.clip(g, -share, share)

    x = np.clip(robot.home(), lo, hi)
    r = excess(x)
    for _ in range(LIGHT_ITERATIONS):
        over = r != 0.0
        if not over.any():
            break
        jac = scale[:, None] * pin.computeGeneralizedGravityDerivatives(
            model, data, robot.configuration(x))
        j = jac[over]
        step = -j.T @ np.linalg.solve(j @ j.T + 1e-6 * np.eye(j.shape[0]), r[over])
        norm = float(np.max(np.abs(step)))
        if norm > LIGHT_STEP:
            step *= LIGHT_STEP / norm
        for _ in range(LIGHT_HALVINGS + 1):
            trial = np.clip(x + step, lo, hi)
            r_trial = excess(trial)
            if float(r_trial @ r_trial) < float(r @ r) * (1.0 - 1e-9):
                break
            step *= 0.5
        else:  # at a stationary point of the load (an arm held level: ∂G/∂q = 0), probe
            trial, r_trial = _probe(x, r, excess, lo, hi)
            if trial is None:
                break  # no step lowers the excess: as light as this search gets
        x, r = trial, r_trial
    return x


def _probe(x: np.ndarray, r: np.ndarray, excess: Callable[[np.ndarray], np.ndarray],
           lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """The single-joint move of ±:data:`LIGHT_STEP` from ``x`` that lowers ``Σ r²`` most (the
    first joint and the + sign on a tie), or ``(None, r)`` when none does.
    """
    best, best_r, least = None, r, float(r @ r) * (1.0 - 1e-9)
    for k in range(x.size):
        for sign in (1.0, -1.0):
            trial = x.copy()
            trial[k] = np.clip(x[k] + sign * LIGHT_STEP, lo[k], hi[k])
            r_trial = excess(trial)
            if float(r_trial @ r_trial) < least:
                best, best_r, least = trial, r_trial, float(r_trial @ r_trial)
    return best, best_r


def least_load_configuration(robot: Robot, iterations: int = 40) -> np.ndarray:
    """Joint coordinates (nv,) near mid-range where gravity loads the actuators least: damped
    Gauss–Newton on ``Σ_i (G_i(q)/limit_i)²`` over every joint from the mid-range configuration,
    each step at most 0.2 rad, kept inside the joint ranges with a tenth of each range to spare.
    Unlike :func:`light_configuration` it also moves joints already within a share (a head whose
    Coulomb friction takes a third of its limit is relieved of its weight too).
    """
    model, data = robot.model, robot.model.createData()
    lo, hi, scale = _search_box(robot)
    x = robot.home()
    for _ in range(iterations):
        q = robot.configuration(x)
        r = scale * pin.computeGeneralizedGravity(model, data, q)
        jac = scale[:, None] * pin.computeGeneralizedGravityDerivatives(model, data, q)
        step = np.linalg.solve(jac.T @ jac + 1e-3 * np.eye(robot.nv), -jac.T @ r)
        norm = float(np.max(np.abs(step)))
        if norm > 0.2:
            step *= 0.2 / norm
        x = np.clip(x + step, lo, hi)
        if norm < 1e-6:
            break
    return x


#: How far the inertia at a moved centre may differ from the mid-range one, in any direction:
#: the torque-unit gains are made at mid-range (ftnn.controllers.tuning.nominal_configuration).
INERTIA_FACTOR = 4.0


def inertia_close(robot: Robot, home: np.ndarray, centre: np.ndarray) -> bool:
    """Whether every eigenvalue of ``M(centre)⁻¹ M(home)`` lies within
    ``[1/INERTIA_FACTOR, INERTIA_FACTOR]``.
    """
    model, data = robot.model, robot.model.createData()
    m0 = pin.crba(model, data, robot.configuration(home)).copy()
    m1 = pin.crba(model, data, robot.configuration(centre)).copy()
    m0, m1 = 0.5 * (m0 + m0.T), 0.5 * (m1 + m1.T)
    lam = np.real(np.linalg.eigvals(np.linalg.solve(m1, m0)))
    return bool(lam.min() >= 1.0 / INERTIA_FACTOR and lam.max() <= INERTIA_FACTOR)


def performable_sinusoid(robot: Robot, amplitude: np.ndarray, omega: float,
                         friction: Friction | None = None,
                         ) -> tuple[np.ndarray, np.ndarray, str, str]:
    """``(amplitude, centre, note, weight)`` of the default sinusoid (``amplitude`` (nv,)
    [rad or m] about the mid-range configuration at ``omega`` [rad/s]), changed where its
    feedforward with the plant's ``friction`` passes :data:`EFFORT_SHARE` of an effort limit
    (module docstring); ``note`` is ``""`` when unchanged, ``weight`` is
    :func:`unheld_weight`'s line when no sinusoid fits because the robot's weight alone passes a
    limit at the lightest posture found (``""`` otherwise).
    """
    lo, hi = robot.joint_limits()
    home = robot.home()
    limit = np.array(robot.effort_limit, dtype=float)
    if not np.any(np.isfinite(limit) & (limit > 0)):
        return amplitude, home, "", ""
    walks: dict[float, list[tuple[float, np.ndarray]]] = {}
    lights: dict[float, np.ndarray] = {}

    def walk(target: float) -> list[tuple[float, np.ndarray]]:
        """(step, centre) from mid-range towards the posture of ``target``, up to the guard."""
        if target not in walks:
            lights[target] = (light_configuration(robot, target) if target > 0
                              else least_load_configuration(robot))
            walks[target] = []
            for step in CENTRE_STEPS[1:]:
                centre = home + step * (lights[target] - home)
                if not inertia_close(robot, home, centre):
                    break  # further on, the gains made at mid-range no longer hold
                walks[target].append((step, centre))
        return walks[target]

    best: tuple[float, np.ndarray, np.ndarray, float, float, float] | None = None
    for factor in AMPLITUDE_FACTORS:  # the largest motion first
        candidates = [(0.0, home, GRAVITY_TARGETS[0])]
        for target in GRAVITY_TARGETS:
            if best is not None:  # mid-range alone fits nothing at this amplitude
                candidates += [(st, c, target) for st, c in walk(target)]
        for step, centre, target in candidates:
            room = np.minimum(centre - lo, hi - centre)  # the sinusoid stays inside the range
            amp = np.minimum(factor * amplitude, np.where(np.isfinite(room), 0.8 * room, np.inf))
            worst = float(np.max(feedforward_ratio(robot, amp, omega, centre, friction)))
            if best is None or worst < best[0]:
                best = (worst, amp, centre, factor, step, target)
            if worst <= EFFORT_SHARE:
                note = _note(robot, factor, step, target, centre - home, worst, fits=True)
                return amp, centre, note, ""
    assert best is not None
    worst, amp, centre, factor, step, target = best
    amp, worst, halved = halve_overloaded(robot, amp, omega, centre, friction)
    note = _note(robot, factor, step, target, centre - home, worst, fits=worst <= EFFORT_SHARE,
                 halved=halved)
    lightest = min(lights.values(), key=lambda x: float(np.abs(gravity_ratio(robot, x)).max()),
                   default=None)
    weight = "" if lightest is None else unheld_weight(robot, lightest)
    return amp, centre, note, weight


#: How many times :func:`halve_overloaded` may halve one joint's amplitude (to 1/64 of it).
HALVINGS = 6


def halve_overloaded(robot: Robot, amplitude: np.ndarray, omega: float, centre: np.ndarray,
                     friction: Friction | None = None) -> tuple[np.ndarray, float, dict[int, int]]:
    """``(amplitude, worst, halved)``: ``amplitude`` (nv,) [rad or m] with the amplitude of each
    joint whose feedforward ratio (:func:`feedforward_ratio`) still passes
    :data:`EFFORT_SHARE` halved, all such joints at once, until every joint fits or each of them
    has been halved :data:`HALVINGS` times; ``worst`` the largest ratio left and ``halved`` the
    halvings per joint index. The last resort when no uniform reduction fits: a joint that
    carries a heavy body (a humanoid's waist, 20 kg·m² about it) is loaded by its own
    acceleration ``M_ii q̈d,i`` more than by the others'.
    """
    amp = np.array(amplitude, dtype=float)
    count = np.zeros(amp.size, dtype=int)
    ratio = feedforward_ratio(robot, amp, omega, centre, friction)
    while True:
        over = (ratio > EFFORT_SHARE) & (count < HALVINGS) & (amp > 0)
        if not over.any():
            break
        amp[over] *= 0.5
        count[over] += 1
        ratio = feedforward_ratio(robot, amp, omega, centre, friction)
    return amp, float(np.max(ratio)), {int(i): int(count[i]) for i in np.flatnonzero(count)}


def unheld_weight(robot: Robot, light: np.ndarray) -> str:
    """The header's line when gravity alone passes an effort limit at ``light`` (nv,), the
    lightest posture :func:`light_configuration` found: the joint, its gravity load ``|G_i|`` and
    its limit [N·m or N]; ``""`` when every joint holds the weight there.
    """
    ratio = np.abs(gravity_ratio(robot, light))
    i = int(np.argmax(ratio))
    if ratio[i] <= 1.0:
        return ""
    limit = float(robot.effort_limit[i])
    unit = "N" if coordinate_units(robot.model)[i] == "m" else "N·m"
    return (f"note: the robot cannot hold its own weight within its URDF effort limits: gravity "
            f"alone asks {robot.joint_names[i]} for {ratio[i] * limit:.4g} {unit} (limit "
            f"{limit:.4g} {unit}) at the lightest posture found from mid-range, so this run "
            "passes that limit whatever the controller (docs/tuning.md)")


#: Joints named in the note when the centre moved, the largest shifts first.
NAMED_SHIFTS = 3


def _note(robot: Robot, factor: float, step: float, target: float, shift: np.ndarray,
          worst: float, fits: bool, halved: dict[int, int] | None = None) -> str:
    """What was changed, for the run's header ("" for the rule's sinusoid as it is); ``shift``
    (nv,) [rad or m] is the centre's move from mid-range, ``halved`` the halvings per joint of
    :func:`halve_overloaded`.
    """
    changes = []
    if factor < 1.0:
        changes.append(f"amplitude × {factor:g}")
    if halved:
        named = sorted(halved, key=lambda i: (-halved[i], i))[:NAMED_SHIFTS]
        said = ", ".join(f"{robot.joint_names[i]} × 1/{2 ** halved[i]}" for i in named)
        more = f" and {len(halved) - len(named)} more" if len(halved) > len(named) else ""
        changes.append(f"on the joints its torque still overloaded, amplitude halved further "
                       f"({said}{more})")
    if step > 0.0:
        big = [i for i in np.argsort(-np.abs(shift), kind="stable")[:NAMED_SHIFTS]
               if abs(shift[i]) > 0.0]
        moved = ", ".join(f"{robot.joint_names[i]} {shift[i]:+.2g}" for i in big)
        towards = (f"the nearest posture where gravity alone takes at most {target:.0%} of each "
                   "limit" if target > 0 else "the posture of least gravity load found")
        changes.append(f"centre {step:.0%} of the way from mid-range to {towards} ({moved})")
    if fits and not changes:
        return ""
    if fits:
        return (f"reference: the default sinusoid with {' and '.join(changes)}, so that its own "
                f"torque stays within {EFFORT_SHARE:.0%} of the URDF effort limits (its peak: "
                f"{worst:.0%}; docs/tuning.md)")
    least = " and ".join(changes) or "the rule's"
    return (f"reference: no default sinusoid keeps its own torque within {EFFORT_SHARE:.0%} of "
            f"the URDF effort limits; the one needing the least ({least}) needs {worst:.3g}× a "
            "limit (a smaller reference of your own, or --saturate to clip)")
