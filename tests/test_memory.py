"""The learners' processes keep freed memory for reuse (the speed is measured in benchmarks/, not here)."""

import platform
import subprocess
import sys

import pytest

from twolink_edu import memory


def test_importing_the_learners_asks_the_allocator_once():
    import twolink_edu.algos  # noqa: F401  (the import makes the request)

    assert memory.keep_freed_memory.cache_info().currsize == 1
    assert memory.keep_freed_memory() == memory.keep_freed_memory()  # asked once: the same answer


@pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc only")
def test_on_glibc_the_allocator_takes_the_request_and_the_numbers_do_not_depend_on_it():
    assert memory.keep_freed_memory() is True
    code = (
        "import sys, numpy as np, twolink_edu; from twolink_edu import memory; from twolink_edu.algos import ddpg; "
        "memory.keep_freed_memory.__wrapped__(int(sys.argv[1])); "  # the pad asked for: 64 MiB, or glibc's own 0
        "a = ddpg.train('twolink_edu/Reach-v0', ddpg.Config(hidden_sizes=(16,), learning_starts=50), seed=1, "
        "episodes=2); print(repr(a.history['return'].tolist()), a.actor.net.theta.sum())"
    )
    runs = [
        subprocess.run([sys.executable, "-c", code, str(pad)], capture_output=True, text=True, check=True).stdout
        for pad in (memory.PAD, 0)
    ]
    assert runs[0] == runs[1] and runs[0]
