"""No process we start outlives its parent, even when the parent is killed with SIGKILL (no clean-up runs)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import psutil
import pytest

TRAIN = textwrap.dedent(
    """
    import sys
    from twolink_edu.algos import a3c, ppo

    if __name__ == "__main__":
        learner = {"a3c": a3c, "ppo": ppo}[sys.argv[1]]
        cfg = learner.Config(workers=2, hidden_sizes=(16,))
        learner.train("twolink_edu/Reach-v0", cfg, seed=0, total_steps=10**9)
    """
)
GRACE_SECONDS = 10


def _kill_and_check(cmd: list[str], n_children: int, cwd) -> None:
    parent = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    children: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 120
        while True:
            children = psutil.Process(parent.pid).children(recursive=True)
            if len(children) >= n_children:
                break
            assert parent.poll() is None, f"{cmd} exited early with {parent.returncode}"
            assert time.monotonic() < deadline, f"{cmd} started only {len(children)} processes"
            time.sleep(0.2)
        time.sleep(2.0)  # let the workers get into their loops
        children = psutil.Process(parent.pid).children(recursive=True)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        gone, alive = psutil.wait_procs(children, timeout=GRACE_SECONDS)
        assert not alive, f"still running {GRACE_SECONDS} s after their parent was killed: {alive}"
    finally:  # whatever a failure left is not the next test's problem
        for p in [*children, *psutil.Process().children(recursive=True)]:
            if p.is_running() and (p in children or p.pid == parent.pid):
                p.kill()


@pytest.mark.parametrize("learner", ["a3c", "ppo"])
def test_workers_die_with_a_killed_trainer(tmp_path, learner):
    script = tmp_path / "train.py"
    script.write_text(TRAIN)
    # the parent starts a resource tracker and two workers
    _kill_and_check([sys.executable, str(script), learner], n_children=3, cwd=tmp_path)


def test_reproduce_leaves_nothing_running_when_killed(tmp_path):
    cmd = [
        sys.executable, "-m", "twolink_edu", "reproduce", "fig6", "--results", str(tmp_path / "runs"),
        "--out", str(tmp_path / "figs"), "--seeds", "1", "--jobs", "2", "--no-progress",
    ]  # fmt: skip
    # two pool workers (DDPG, and A3C with its two workers) and resource trackers
    _kill_and_check(cmd, n_children=5, cwd=tmp_path)


POOL = textwrap.dedent(
    """
    import multiprocessing
    import signal
    import sys
    import time

    from tqdm import tqdm

    from twolink_edu.processes import run_pool


    def run(seconds):  # a run holds semaphores of its own and of its process (a progress bar's lock)
        lock = multiprocessing.get_context("spawn").Lock()
        tqdm.get_lock()
        for _ in range(int(seconds * 10)):  # a run's main thread comes back to Python often: a signal that the
            time.sleep(0.1)  # kernel gives another of its threads (BLAS's, say) is acted on there
        return lock is not None


    if __name__ == "__main__":
        signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal (a background job ignores it)
        with run_pool(2) as pool:
            if sys.argv[1] == "busy":  # six runs on two workers
                futures = [pool.submit(run, 120) for _ in range(6)]
                for future in futures:
                    future.result()
            else:  # one worker, idle after its run
                pool.submit(run, 0).result()
                run(120)
    """
)


@pytest.mark.parametrize("workers", ["busy", "idle"])
def test_ctrl_c_stops_a_pool_of_runs_at_once_and_cleanly(tmp_path, workers):
    """Ctrl-C (SIGINT to the process group) leaves a pool at once: the queued tasks are cancelled, the running ones
    stopped; the executor's own exit would wait for every queued one (here six tasks of two minutes on two workers).
    The workers release what they hold, so no warning of leaked semaphores follows the interruption."""
    script = tmp_path / "pool.py"
    script.write_text(POOL)
    parent = subprocess.Popen([sys.executable, str(script), workers], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, start_new_session=True)  # fmt: skip
    try:
        deadline, n = time.monotonic() + 120, 2 if workers == "busy" else 1
        while (
            len(busy := [p for p in psutil.Process(parent.pid).children() if "spawn_main" in " ".join(p.cmdline())]) < n
        ):
            assert parent.poll() is None and time.monotonic() < deadline, f"the pool did not start its {n} workers"
            time.sleep(0.2)
        time.sleep(3)  # the workers have taken their first tasks
        os.killpg(parent.pid, signal.SIGINT)
        start = time.monotonic()
        parent.wait(timeout=60)
        assert time.monotonic() - start < 30
        gone, alive = psutil.wait_procs(busy, timeout=GRACE_SECONDS)
        assert not alive, alive
        stderr = parent.stderr.read().decode()  # its end: every process holding it has gone, the tracker too
        assert "KeyboardInterrupt" in stderr and "leaked" not in stderr, stderr
    finally:
        if parent.poll() is None:
            os.killpg(parent.pid, signal.SIGKILL)
            parent.wait()
