"""What the exercise tests use to check a student's answer, with messages a student can act on.

The tests in ``exercises/*/tests/`` call a student's function through :func:`call`, which

* says clearly when the name is missing (the cell was not run, or the function was renamed),
* stops it after a time limit (an endless loop fails that one test, it does not hang the grader),
* reports an exception the function raised, naming the function and the input,
* says "not done yet" when the function still returns ``None`` or ``...`` (the unfilled template),

and compares results with :func:`close`, which checks the shape before the values.
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

import numpy as np

TIME_LIMIT = 5.0
"""Seconds one call of a student's function may take before the test fails."""
HIDDEN_SEED_ENV = "TWOLINK_EDU_GRADER_SEED"
HIDDEN_SEED: ContextVar[int | None] = ContextVar("hidden_seed", default=None)
"""The seed of the grading under way (set by the grader for the thread that grades)."""


def hidden_rng(stream: int) -> np.random.Generator:
    """The generator of a hidden test's inputs: seeded by the grader, fresh at each grading (stream: the test's own).

    The seed lives in the grading process only (``twolink-edu grade`` picks it, ``--seed`` fixes it),
    never in the student's process, so a hidden test's inputs cannot be known in advance.  Outside
    a grading (the master notebook run by hand) it is ``$TWOLINK_EDU_GRADER_SEED``, else 0.
    """
    import os

    seed = HIDDEN_SEED.get()
    if seed is None:
        seed = int(os.environ.get(HIDDEN_SEED_ENV) or 0)
    return np.random.default_rng([seed, stream])


class TimeLimitExceeded(Exception):
    """A student's function ran longer than its time limit (an ``Exception``, so the grader catches it)."""


@contextmanager
def time_limit(seconds: float = TIME_LIMIT, what: str = "the code") -> Iterator[None]:
    """Raise :class:`TimeLimitExceeded` in the block after ``seconds`` (SIGALRM; main thread on POSIX only)."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:  # e.g. Windows: no limit, the grader's cell timeout still applies
        yield
        return

    def expire(signum, frame):
        raise TimeLimitExceeded(f"{what} did not finish within {seconds:g} s: is there a loop that never ends?")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _shown(value: Any) -> str:
    """An argument as a student would type it: arrays as numbers, NumPy scalars as Python's (``0.5``, not
    ``np.float64(0.5)``)."""
    if isinstance(value, np.ndarray):
        return np.array2string(value, precision=4)
    return repr(value.item() if isinstance(value, np.generic) else value)


def _show(args: tuple, kwargs: dict) -> str:
    parts = [_shown(a) for a in args] + [f"{k}={_shown(v)}" for k, v in kwargs.items()]
    text = ", ".join(parts)
    return text if len(text) < 200 else text[:197] + "..."


def _run(f: Any, name: str, args: tuple, kwargs: dict, seconds: float) -> tuple[str, Any, Exception | None]:
    """``(the call as text, its result, the exception it raised or None)``; a missing name or a hang raise."""
    if f is None:
        raise AssertionError(
            f"`{name}` is not defined: run the cell that defines it, and keep its name `{name}` "
            "(a syntax error in that cell also leaves it undefined)"
        )
    if not callable(f):
        raise AssertionError(f"`{name}` should be a function, but it is a {type(f).__name__}")
    shown = f"{name}({_show(args, kwargs)})"
    try:
        if getattr(f, "limits_itself", False):  # the grader's stand-in: the student's process is timed by its CPU
            return shown, f(*args, **kwargs), None
        with time_limit(seconds, shown):
            return shown, f(*args, **kwargs), None
    except TimeLimitExceeded:
        raise
    except Exception as err:
        return shown, None, err


def _unwritten(shown: str, out: Any) -> None:
    if out is None or out is Ellipsis:
        raise AssertionError(f"{shown} returned {out!r}: the function is not written yet (replace the `...`)")


def call(f: Any, name: str, *args: Any, seconds: float = TIME_LIMIT, **kwargs: Any) -> Any:
    """``f(*args, **kwargs)`` for a student's function ``f`` called ``name``, with clear failures."""
    shown, out, err = _run(f, name, args, kwargs, seconds)
    if err is not None:
        raise AssertionError(f"{shown} raised {type(err).__name__}: {err}") from err
    _unwritten(shown, out)
    return out


def raises(exc: type[Exception], f: Any, name: str, *args: Any, **kwargs: Any) -> None:
    """Check that the student's ``f(*args)`` raises ``exc`` (for inputs that must be refused)."""
    shown, out, err = _run(f, name, args, kwargs, TIME_LIMIT)
    if isinstance(err, exc):
        return
    if err is not None:
        raise AssertionError(f"{shown} should raise {exc.__name__}, but raised {type(err).__name__}: {err}") from err
    _unwritten(shown, out)
    raise AssertionError(f"{shown} should raise {exc.__name__}, but returned {out!r}")


def close(got: Any, want: Any, what: str, rtol: float = 1e-6, atol: float = 1e-8) -> None:
    """Check ``got`` against ``want``: first its shape, then every value (NaN counts as wrong)."""
    want = np.asarray(want, dtype=float)
    try:
        got_a = np.asarray(got, dtype=float)
    except (TypeError, ValueError) as err:
        raise AssertionError(f"{what} should be numbers of shape {want.shape}, got {got!r}") from err
    if got_a.shape != want.shape:
        raise AssertionError(f"{what} has shape {got_a.shape}, expected {want.shape}")
    if not np.all(np.isfinite(got_a) | ~np.isfinite(want)):
        raise AssertionError(f"{what} holds NaN or inf: {np.array2string(got_a, precision=4)}")
    wrong = ~np.isclose(got_a, want, rtol=rtol, atol=atol, equal_nan=True)
    if wrong.any():
        err = np.abs(got_a - want)
        i = np.unravel_index(int(np.argmax(np.where(np.isfinite(err), err, 0.0))), err.shape) if err.ndim else ()
        where = tuple(int(k) for k in i)
        at = f" at index {where}" if where else ""  # a single number has no index to name
        many = f"{int(wrong.sum())} of {wrong.size} entries are wrong; " if wrong.ndim else ""
        shown = err[wrong & np.isfinite(err)]  # the digits that show the smallest wrong entry's error show them all
        digits = _digits(float(shown.min()) if shown.size else float(err[i]), float(np.abs(want).max(initial=0.0)))
        raise AssertionError(  # where first: a report that cuts a long line keeps it
            f"{what} is wrong{at} ({many}largest error {float(err[i]):.3g}): expected "
            f"{np.array2string(want, precision=digits)}, got {np.array2string(got_a, precision=digits)}"
        )


def _digits(error: float, size: float) -> int:
    """Digits after the point that show an ``error`` in a number of ``size``: 5, or more for a smaller error."""
    if not (np.isfinite(error) and error > 0):
        return 5
    return int(min(17, max(5, np.ceil(-np.log10(error)) + 1, np.ceil(np.log10(max(size, 1e-300)) - np.log10(error)))))


def same(got: Any, want: Any, what: str) -> None:
    """Check an exact answer (a bool, an int, a string)."""
    if isinstance(want, bool):
        if not isinstance(got, (bool, np.bool_)):
            raise AssertionError(f"{what} should be True or False, got {got!r}")
        got = bool(got)
    elif isinstance(want, int):
        if not isinstance(got, (int, np.integer)) or isinstance(got, bool):
            if isinstance(got, float) and math.isfinite(got) and got == int(got):
                got = int(got)
            else:
                raise AssertionError(f"{what} should be a whole number, got {got!r}")
    if got != want:
        raise AssertionError(f"{what} is wrong: expected {want!r}, got {got!r}")
