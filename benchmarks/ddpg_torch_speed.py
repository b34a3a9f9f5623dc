"""One DDPG learning step, NumPy (ours) vs the same step in PyTorch (appendix A1).

Not a test: run it by hand, ``python benchmarks/ddpg_torch_speed.py``, on an idle machine.
Each framework runs in its own process with one thread, float32, at the paper's two set-ups;
the processes alternate ``--rounds`` times and the table shows median microseconds per step
and the ratio PyTorch / NumPy (> 1: NumPy is faster).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
SETUPS = ("Fig. 6 (2x200, batch 16)", "Fig. 7 (128-128-64-64 LN, batch 128)")


def worker(framework: str, steps: int) -> dict[str, float]:
    import numpy as np

    import twolink_edu  # noqa: F401
    from twolink_edu.algos import ddpg

    if framework == "torch":
        import torch

        from twolink_edu.torch_ddpg import TorchDDPG

        torch.set_num_threads(1)
    out = {}
    for name, cfg in zip(SETUPS, (ddpg.Config(), ddpg.Config.fig7()), strict=True):
        agent = ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, total_steps=600)  # fills the replay buffer
        rng = np.random.default_rng(0)
        batches = [agent.replay.sample(cfg.batch_size, rng) for _ in range(steps)]
        learn = TorchDDPG(agent).learn if framework == "torch" else agent.learn
        for b in batches[:20]:  # warm up
            learn(b)
        times = []
        for _ in range(5):
            start = time.perf_counter()
            for b in batches:
                learn(b)
            times.append((time.perf_counter() - start) / steps * 1e6)
        out[name] = sorted(times)[2]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--worker", choices=["numpy", "torch"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker, args.steps)))
        return
    env = {**os.environ, **ONE_THREAD}
    runs: dict[str, list[dict[str, float]]] = {"numpy": [], "torch": []}
    for _ in range(args.rounds):
        for framework in runs:
            cmd = [sys.executable, __file__, "--worker", framework, "--steps", str(args.steps)]
            out = subprocess.run(cmd, env=env, capture_output=True, check=True, text=True).stdout
            runs[framework].append(json.loads(out.strip().splitlines()[-1]))

    import numpy as np
    import torch

    print(
        f"median µs per DDPG learning step, {args.rounds} alternating runs; float32, one thread "
        f"(numpy {np.__version__}, torch {torch.__version__})"
    )
    print("| set-up | NumPy µs | PyTorch µs | PyTorch/NumPy |")
    print("|---|---|---|---|")
    for name in SETUPS:
        ours = float(np.median([r[name] for r in runs["numpy"]]))
        theirs = float(np.median([r[name] for r in runs["torch"]]))
        print(f"| {name} | {ours:.0f} | {theirs:.0f} | {theirs / ours:.2f}x |")


if __name__ == "__main__":
    main()
