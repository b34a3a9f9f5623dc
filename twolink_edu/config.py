"""Every default value of the package, in one place, with where it comes from.

Each value carries a comment naming its source:

* ``paper §6.2`` -- stated in the paper's experimental set-up;
* ``lineage``   -- the public tutorial environment the paper's set-up comes from
  (a pyglet two-link arm, ``arm_env.py``); see the README, "Where the set-up comes from";
* ``ours``      -- chosen by this project, with the reason.

Quick mode
----------
``TWOLINK_EDU_QUICK=1`` in the environment (the test suite sets it) makes every
notebook finish in seconds.  Notebooks read :data:`QUICK` and write, e.g.,
``n = 20 if QUICK else 2000``.
"""

from __future__ import annotations

import os


def _flag(name: str) -> bool:
    value = os.environ.get(name, "").strip().lower()
    if value in ("", "0", "false", "no", "off"):
        return False
    if value in ("1", "true", "yes", "on"):
        return True
    raise ValueError(f"{name}={value!r} is not understood: set it to 1 (on) or 0 (off).")


def check_environment() -> None:
    """A one-line :class:`ValueError` now if an environment variable of twolink-edu holds a value it cannot read."""
    _flag("TWOLINK_EDU_QUICK")
    gl = os.environ.get("MUJOCO_GL", "").strip().lower()
    if gl not in MUJOCO_GL_VALUES:
        raise ValueError(
            f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not a value MuJoCo knows: set MUJOCO_GL=egl (offscreen, the "
            "default), osmesa or glfw, or unset it"
        )


MUJOCO_GL_VALUES = ("", "egl", "osmesa", "glfw", "glx", "wgl", "cgl", "disable", "disabled", "off", "false", "0",
                    "enable", "enabled", "on", "true", "1")  # fmt: skip
"""The values of ``MUJOCO_GL`` that MuJoCo accepts (on some platform: it says which are its own)."""


def __getattr__(name: str) -> bool:
    # QUICK: True when notebooks and commands should run small budgets (TWOLINK_EDU_QUICK=1, set by the tests). Read
    # when asked for, so that a bad value is a clear error where it is used, not a failure to import the package.
    if name == "QUICK":
        return _flag("TWOLINK_EDU_QUICK")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- the arm (Table 1 and §6.2) -------------------------------------------------
LINK_LENGTHS: tuple[float, float] = (100.0, 100.0)  # paper §6.2: "the arm length of the two sections is 100"
LINK_WIDTH: float = 5.0  # paper §6.2: "the arm width is 5" (drawing only)
DELTA_Q: float = 0.1  # lineage: an action of 1 turns a joint by 0.1 rad per step (the paper's "rotation speed 1")

# --- the target -------------------------------------------------------------------
TARGET_SIZE: float = 20.0  # paper §6.2: "the side length of the target is 20"
# ours: target centres uniform in a box of half-width (l1 + l2) / 2, [-100, 100]^2 for the paper's arm, always
# inside its 200-reach disc (ReachTask.target_box)
FIXED_TARGET: tuple[float, float] = (100.0, 100.0)  # ours: default target of the "fixed" mode (reachable)

# --- the reward and the episode (Eqs. 14-16; errata in the README) -------------------
REACH_SCALE: float = 200.0  # lineage: distances and coordinates are divided by the reach l1 + l2 = 200
INSIDE_REWARD: float = 1.0  # lineage: +1 for every step the tip is inside the target
SUCCESS_REWARD: float = 10.0  # paper Eq. 15: +10 once, when the hold completes
HOLD_STEPS: int = 50  # paper §6.2 (as corrected, README errata): 50 consecutive steps inside is a success
MAX_EPISODE_STEPS: int = 300  # paper §6.2: "the maximum number of steps per episode is set to 300"

# --- the physical arm (pymunk, chapter 03) ------------------------------------------
LINK_MASS: float = 1.0  # ours: 1 per link (the paper's arm is kinematic: it has no masses)
STEP_TIME: float = 0.05  # ours: one env step is 0.05 s of simulated time, so a full rate is 0.1 / 0.05 = 2 rad/s
SUBSTEPS: int = 10  # ours: physics steps per env step; the one-sub-step lag is then 0.01 rad at full rate
MAX_TORQUE: float = 1e9  # ours: "ample" -- the motors reach the commanded rate within a sub-step or two
GRAVITY: float = 981.0  # ours: with gravity on, 9.81 m/s^2 if one unit is 1 cm (links of 1 m); off by default

# --- evaluation ---------------------------------------------------------------------
EVAL_EPISODES: int = 100  # ours: large enough that a success rate is known to about +-3 points
EVAL_SEED: int = 10_000  # ours: evaluation seeds 10000, 10001, ... never used for training

# --- the full-scale runs (chapters 08-11) -------------------------------------------------
RUN_EPISODES: int = 2000  # paper Figs. 6-7: the curves span 2000 episodes
RUN_SEEDS: int = 5  # ours: seeds per curve (the paper shows one run; five give an interval and a rank test)

# --- the traditional controller (chapter 02) -------------------------------------------
IK_GAIN: float = 1.0  # ours: a = clip(K * (q* - q) / DELTA_Q); K = 1 moves at full speed until within one step
TASK_SPACE_GAIN: float = 0.5  # ours: the task-space controller closes half the tip's error per step
TASK_SPACE_DAMPING: float = 10.0  # ours: its damped least squares, in units of length (a tenth of a link)
TUNING_SEED: int = 20_000  # ours: a controller's gain is tuned on episodes 20000, 20001, ...: apart from evaluation's
TUNING_EPISODES: int = 30  # ours: episodes per gain of a sweep (chapter 10, §10.5)
