"""The reaching task: target, state (7 values), reward (Eqs. 14-16) and episode rules.

One implementation of the rules, on arrays of any number of arms, shared by the
kinematic arm (:mod:`twolink_edu.envs.kinematic`), its vectorised form and the physics
arm.  What differs between those is only how a joint command moves the arm.

The paper's Eqs. 14-15 and its termination rule are garbled; the README's errata table gives the
corrected rules used here:

* ``r1 = -d / 200``, ``d`` the Euclidean distance from tip to target centre (Eq. 14);
* ``+1`` for each step the tip is inside the target, ``+10`` once when the hold
  completes (Eq. 15); ``R`` is their sum (Eq. 16);
* success = ``HOLD_STEPS`` (50) consecutive steps inside; the episode then terminates;
  it is truncated after ``MAX_EPISODE_STEPS`` (300) steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from twolink_edu import config
from twolink_edu.kinematics import forward_kinematics, wrap_angle
from twolink_edu.kinematics3d import forward_kinematics_3d

OBS_SIZE = 7
"""The planar arm's state: elbow, tip and base relative to the target (2 values each), and the inside flag."""
ACT_SIZE = 2
"""The planar arm's joints."""
DIMS = (2, 3)
AXES = "xyz"
RESET_OPTIONS = ("target", "q")


@dataclass(frozen=True)
class ReachTask:
    """Parameters of the reaching task (defaults: ``twolink_edu.config``, with sources).

    ``dims`` is the space the arm reaches in: 2, the paper's planar arm (two joints, ``Reach-v0``), or 3, the
    spatial arm of chapter 11 (:mod:`twolink_edu.kinematics3d`: base yaw, shoulder and elbow pitch, three joints,
    ``Reach3D-v0``), whose upper arm and forearm are ``l1`` and ``l2``.  The rules are the same in both: a target
    square or cube of side ``target_size``, the distance to its centre in Eq. 14, the hold, the truncation; the
    state is elbow, tip and base relative to the target, scaled, and the inside flag (7 values in the plane).  In
    space it also holds the base's heading ``(cos q1, sin q1)`` (12 values): positions alone do not tell the pose
    ``(q1, q2, q3)`` from ``(q1 + pi, pi - q2, -q3)``, which puts elbow and tip at the same points but moves them
    the other way under the same pitch command, so without the heading the state would not be Markov.
    """

    l1: float = config.LINK_LENGTHS[0]
    l2: float = config.LINK_LENGTHS[1]
    delta_q: float = config.DELTA_Q
    target_size: float = config.TARGET_SIZE
    target_range: float | None = None
    """Target centres are drawn uniform in ``[-target_range, target_range]^dims``; None: derived from the arm's
    workspace, half its reach ``(l1 + l2) / 2`` (the paper's arm: 100)."""
    reach_scale: float = config.REACH_SCALE
    inside_reward: float = config.INSIDE_REWARD
    success_reward: float = config.SUCCESS_REWARD
    hold_steps: int = config.HOLD_STEPS
    max_episode_steps: int | None = config.MAX_EPISODE_STEPS
    """Truncate after this many steps; None: never here (``gym.make``'s ``TimeLimit`` wrapper truncates)."""
    refund_broken_holds: bool = False
    """Ours, the sound variant (``ReachSound-v0``): a hold broken before it completes pays back its +1s.

    Eqs. 14-16 pay +1 for every step inside, and only a completed hold ends the episode: an arm that
    drifts in and out collects far more over 300 steps than one that reaches and holds (at most 60).
    With the refund, an episode that never breaks a hold earns exactly what Eqs. 14-16 pay, and no
    episode can earn more than reaching and holding does.
    """
    dims: int = 2
    """The space the arm reaches in: 2 (the planar arm) or 3 (the spatial arm)."""
    action_delay: int = 0
    """Ours, a dynamics error (chapter 10): the joints move by the rates commanded this many steps earlier.

    0 is the paper's arm.  A command that reaches the motors late (a slow bus, a filtered drive) is the
    classic way a feedback loop tuned without it overshoots; the state does not show the commands in flight.
    """

    def __post_init__(self) -> None:
        for name in ("l1", "l2", "delta_q", "target_size", "target_range", "reach_scale"):
            value = getattr(self, name)
            if name == "target_range" and value is None:
                continue
            if isinstance(value, bool) or not (
                isinstance(value, (int, float, np.number)) and np.isfinite(value) and value > 0
            ):
                raise ValueError(f"ReachTask.{name} must be a positive finite number, got {value!r}")
        if isinstance(self.dims, bool) or self.dims not in DIMS:
            raise ValueError(f"ReachTask.dims must be 2 (the planar arm) or 3 (the spatial arm), got {self.dims!r}")
        if not isinstance(self.refund_broken_holds, (bool, np.bool_)):
            raise ValueError(f"ReachTask.refund_broken_holds must be True or False, got {self.refund_broken_holds!r}")
        if isinstance(self.action_delay, bool) or not (
            isinstance(self.action_delay, (int, np.integer)) and 0 <= self.action_delay <= 100
        ):
            raise ValueError(f"ReachTask.action_delay must be 0-100 (whole steps), got {self.action_delay!r}")
        for name in ("hold_steps", "max_episode_steps"):
            value = getattr(self, name)
            if name == "max_episode_steps" and value is None:
                continue
            if isinstance(value, bool) or not (isinstance(value, (int, np.integer)) and value >= 1):
                raise ValueError(f"ReachTask.{name} must be a whole number >= 1, got {value!r}")

    @property
    def reach(self) -> float:
        """Largest distance of the tip from the base, ``l1 + l2``."""
        return self.l1 + self.l2

    @property
    def joints(self) -> int:
        """Joint rates an action holds: two for the planar arm, three for the spatial one (one per dimension)."""
        return self.dims

    @property
    def obs_size(self) -> int:
        """Values in a state: elbow, tip and base relative to the target, (in space) the heading, the inside flag."""
        return 3 * self.dims + 1 + (2 if self.dims == 3 else 0)

    def forward_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Elbow and tip of the arm at joint angles ``q`` (shape ``(..., joints)``)."""
        kinematics = forward_kinematics if self.dims == 2 else forward_kinematics_3d
        return kinematics(q, self.l1, self.l2)

    def distance(self, p: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Euclidean distance between points ``p`` and ``g`` (shape ``(..., dims)``), by ``hypot`` axis by axis."""
        d = np.hypot(p[..., 0] - g[..., 0], p[..., 1] - g[..., 1])
        for k in range(2, self.dims):
            d = np.hypot(d, p[..., k] - g[..., k])
        return d

    # --- checking inputs -----------------------------------------------------------
    def check_target(self, g: Any) -> np.ndarray:
        """A target centre as a float array of shape (dims,), or a clear error if it cannot be reached."""
        g = np.asarray(g, dtype=float)
        if g.shape != (self.dims,) or not np.all(np.isfinite(g)):
            axes = ", ".join(AXES[: self.dims])
            raise ValueError(f"a target must be {self.dims} finite numbers ({axes}), got {g!r}")
        r = float(self.distance(g, np.zeros(self.dims)))
        if not abs(self.l1 - self.l2) <= r <= self.reach:
            shape = "ring" if self.dims == 2 else "shell"
            raise ValueError(
                f"target {g.tolist()} is at distance {r:.1f} from the base; the tip reaches "
                f"{abs(self.l1 - self.l2):g} to {self.reach:g}: choose a target within that {shape}"
            )
        return g

    def check_action(self, a: Any, n: int | None = None) -> np.ndarray:
        """Validate and clip actions: shape ``(joints,)`` (or ``(n, joints)``), finite reals; clipped to [-1, 1]."""
        if np.iscomplexobj(a):
            raise ValueError(f"an action must be real numbers, got complex values {np.asarray(a).tolist()}")
        try:
            a = np.asarray(a, dtype=float)
        except (TypeError, ValueError) as err:
            raise ValueError(f"an action must be numbers, got {a!r}") from err
        shape = (self.joints,) if n is None else (n, self.joints)
        if a.shape != shape:
            raise ValueError(
                f"action has shape {a.shape}, expected {shape}: one rate in [-1, 1] per joint"
                + ("" if n is None else " for each arm")
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action holds NaN or inf: {a.tolist()}; a policy produced a non-finite value")
        return np.clip(a, -1.0, 1.0)

    @property
    def target_box(self) -> float:
        """The half-width of the box target centres are drawn in: ``target_range``, or half the arm's reach."""
        return float(self.target_range) if self.target_range is not None else (self.l1 + self.l2) / 2.0

    # --- an episode's start ---------------------------------------------------------
    def draw_start(
        self, rng: np.random.Generator, fixed_target: np.ndarray | None, options: dict | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Target centre ``g`` and start angles ``q`` of a new episode.

        ``g`` is uniform in ``[-target_box, target_box]^dims`` (drawn first) unless a
        fixed target is given; ``q`` is uniform in ``[-pi, pi)^joints``.  ``options`` may set
        ``"target"`` and/or ``"q"`` for this episode (the random draws still happen, so
        the generator advances the same way).
        """
        options = check_options(options)
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: {list(RESET_OPTIONS)}")
        if fixed_target is None:
            g = rng.uniform(-self.target_box, self.target_box, size=self.dims)
        else:
            g = np.array(fixed_target, dtype=float)
        q = rng.uniform(-np.pi, np.pi, size=self.joints)
        if options.get("target") is not None:
            g = self.check_target(options["target"])
        if options.get("q") is not None:
            q = np.asarray(options["q"], dtype=float)
            if q.shape != (self.joints,) or not np.all(np.isfinite(q)):
                raise ValueError(f"options['q'] must be {self.joints} finite joint angles, got {options['q']!r}")
            q = wrap_angle(q)
        return g, q

    # --- what the agent sees and gets ---------------------------------------------------
    def is_inside(self, p_tip: np.ndarray, g: np.ndarray) -> np.ndarray:
        """The tip is inside the target square (cube): ``|x2 - gx| <= 10``, ``|y2 - gy| <= 10`` (and in ``z``)."""
        return np.all(np.abs(p_tip - g) <= self.target_size / 2.0, axis=-1)

    def observe(
        self, p_elbow: np.ndarray, p_tip: np.ndarray, g: np.ndarray, inside: np.ndarray, q: np.ndarray | None = None
    ) -> np.ndarray:
        """The 7-value state (paper §5.3 (2)), as the lineage defines its components.

        ``[(p_elbow - g)/200, (p_tip - g)/200, (0 - g)/200, inside]``, float32, shape (..., obs_size).  In space
        (``dims=3``) the base's heading ``(cos q1, sin q1)`` comes before the inside flag, from the joint angles
        ``q`` (see the class docstring).
        """
        s = self.reach_scale
        parts = [(p_elbow - g) / s, (p_tip - g) / s, -g / s]
        if self.dims == 3:
            if q is None:
                raise ValueError("the spatial arm's state needs its joint angles q: it holds the base's heading")
            q1 = np.asarray(q, dtype=float)[..., 0]
            parts.append(np.stack([np.cos(q1), np.sin(q1)], axis=-1))
        parts.append(np.asarray(inside, dtype=float)[..., None])
        return np.concatenate(parts, axis=-1).astype(np.float32)

    def reward(self, d: np.ndarray, inside: np.ndarray, success: np.ndarray) -> np.ndarray:
        """``R = r1 + r2`` (Eq. 16) with ``r1 = -d/200`` (Eq. 14) and the corrected Eq. 15.

        Shown in chapter 02.
        """
        r1 = -d / self.reach_scale  # Eq. 14 (corrected: Euclidean distance, scaled by the reach)
        r2 = self.inside_reward * inside + self.success_reward * success  # Eq. 15 (corrected, README errata)
        return r1 + r2  # Eq. 16

    def outcome(
        self,
        p_elbow: np.ndarray,
        p_tip: np.ndarray,
        g: np.ndarray,
        hold: np.ndarray,
        t: np.ndarray,
        q: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Everything that follows from the arm's pose after the move of step ``t`` (1-based).

        Returns ``(obs, reward, terminated, truncated, hold, info)``, each over the arms;
        ``hold`` is the updated count of consecutive steps inside (reset when the tip leaves); ``q``, the joint
        angles, for the spatial arm's state.
        """
        d = self.distance(p_tip, g)
        inside = self.is_inside(p_tip, g)
        broken = np.where(inside, 0, hold)  # the steps of a hold the tip has just left unfinished (0 otherwise)
        hold = np.where(inside, hold + 1, 0)
        success = hold >= self.hold_steps
        reward = self.reward(d, inside, success)
        if self.refund_broken_holds:
            reward = reward - self.inside_reward * broken  # the sound variant: a broken hold pays back its +1s
        limit = np.inf if self.max_episode_steps is None else self.max_episode_steps
        truncated = (t >= limit) & ~success
        obs = self.observe(p_elbow, p_tip, g, inside, q)
        info = {"distance": d, "inside": inside, "hold": hold, "is_success": success}
        return obs, reward, success, truncated, hold, info


def check_options(options: Any) -> dict:
    """``reset``'s options as a dict (None: none), or a clear error: Gymnasium's ``options`` is a dict."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(
            f"reset options must be a dict such as {{'target': (x, y), 'q': (q1, q2)}}, got {type(options).__name__} "
            f"{options!r}"
        )
    return dict(options)
