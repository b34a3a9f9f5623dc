"""NumPy networks vs the same networks in PyTorch: forward, forward+backward, Adam step.

Not a test: run it by hand, ``python benchmarks/nn_speed.py``.  Each framework runs in its
own process with one thread (``OPENBLAS_NUM_THREADS=1``, ``torch.set_num_threads(1)``), in
float32, on the paper's network sizes and batches 1, 16 and 128.  The two processes are
started alternately ``--rounds`` times, so that both see the same machine noise; the table
shows median microseconds per call and the ratio PyTorch / NumPy (> 1: NumPy is faster).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
NETWORKS = {  # name: (sizes, layer_norm) -- actors of the paper's Fig. 6 and Fig. 7 runs
    "2x200": ([7, 200, 200, 2], False),
    "128-128-64-64 LN": ([7, 128, 128, 64, 64, 2], True),
}
BATCHES = (1, 16, 128)
OPS = ("forward", "forward+backward", "adam step")


def per_call_us(fn, min_seconds: float = 0.05, repeats: int = 5) -> float:
    """Median over ``repeats`` of the mean time of one call, in microseconds."""
    fn()
    n = 1
    while True:  # calibrate: enough calls for min_seconds
        start = time.perf_counter()
        for _ in range(n):
            fn()
        if time.perf_counter() - start >= min_seconds:
            break
        n *= 2
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - start) / n * 1e6)
    times.sort()
    return times[len(times) // 2]


def numpy_ops(net, opt, x, w) -> dict[str, float]:
    def fwd_bwd():
        _, tape = net.forward(x, keep=True)
        return net.backward(tape, w)

    _, grad = fwd_bwd()
    return {
        "forward": per_call_us(lambda: net.forward(x)),
        "forward+backward": per_call_us(fwd_bwd),
        "adam step": per_call_us(lambda: opt.step(net.theta, grad)),
    }


def torch_ops(net, opt, x, w) -> dict[str, float]:
    import torch

    def forward():
        with torch.no_grad():
            return net(x)

    def fwd_bwd():
        opt.zero_grad(set_to_none=False)
        (net(x) * w).sum().backward()

    fwd_bwd()
    return {
        "forward": per_call_us(forward),
        "forward+backward": per_call_us(fwd_bwd),
        "adam step": per_call_us(opt.step),
    }


def worker(framework: str) -> dict[str, float]:
    """Time every operation of one framework; keys are ``network|batch|operation``."""
    import numpy as np

    from twolink_edu.nn import MLP
    from twolink_edu.optim import Adam

    if framework == "torch":
        import torch

        from twolink_edu.torch_twin import torch_twin

        torch.set_num_threads(1)
    out = {}
    for name, (sizes, ln) in NETWORKS.items():
        net = MLP(sizes, rng=np.random.default_rng(0), layer_norm=ln, output_activation="tanh", dtype=np.float32)
        if framework == "torch":
            net = torch_twin(net)
        for batch in BATCHES:
            # a fresh optimiser per batch size: moments left over from another batch's gradient
            # decay into subnormal floats, which are slow in both frameworks
            if framework == "torch":
                opt = torch.optim.Adam(net.parameters(), lr=1e-4)
            else:
                opt = Adam(net.size, lr=1e-4, dtype=np.float32)
            x = np.random.default_rng(1).normal(size=(batch, sizes[0])).astype(np.float32)
            w = np.ones((batch, sizes[-1]), dtype=np.float32)
            if framework == "torch":
                times = torch_ops(net, opt, torch.from_numpy(x), torch.from_numpy(w))
            else:
                times = numpy_ops(net, opt, x, w)
            out.update({f"{name}|{batch}|{op}": t for op, t in times.items()})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=3, help="alternating runs of each process (default 3)")
    parser.add_argument("--worker", choices=["numpy", "torch"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker)))
        return

    env = {**os.environ, **ONE_THREAD}
    runs: dict[str, list[dict[str, float]]] = {"numpy": [], "torch": []}
    for _ in range(args.rounds):
        for framework in ("numpy", "torch"):
            cmd = [sys.executable, __file__, "--worker", framework]
            runs[framework].append(
                json.loads(subprocess.run(cmd, env=env, capture_output=True, check=True, text=True).stdout)
            )

    import numpy as np
    import torch

    def median(worker: str, key: str) -> float:
        return float(np.median([r[key] for r in runs[worker]]))

    print(
        f"median µs per call over {args.rounds} alternating runs; float32, one thread "
        f"(numpy {np.__version__}, torch {torch.__version__})"
    )
    header = ("network", "batch", "operation", "NumPy µs", "PyTorch µs", "PyTorch/NumPy")
    print("| {:17s} | {:>5s} | {:16s} | {:>9s} | {:>10s} | {:>13s} |".format(*header))
    print(f"|{'-' * 19}|{'-' * 7}|{'-' * 18}|{'-' * 11}|{'-' * 12}|{'-' * 15}|")
    for name in NETWORKS:
        for batch in BATCHES:
            for op in OPS:
                key = f"{name}|{batch}|{op}"
                ours, theirs = median("numpy", key), median("torch", key)
                print(f"| {name:17s} | {batch:5d} | {op:16s} | {ours:9.1f} | {theirs:10.1f} | {theirs / ours:12.2f}x |")


if __name__ == "__main__":
    main()
