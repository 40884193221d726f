#!/usr/bin/python3
"""PyTorch peer of cher-bench: the same shapes and operations, timed the same way.

Run with Debian's interpreter (/usr/bin/python3, which sees python3-torch). Prints CSV rows
(benchmark,reference,unit) on standard output, or JSON with --json; what torch runs on (version,
BLAS as built and as loaded, OPENBLAS_CORETYPE, threads) goes to standard error, and into the JSON.
"""
import os

# one thread everywhere, before torch loads OpenBLAS (whose pthread build has its own pool)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402

STATE_DIM = 30
ACTION_DIM = 8


# what the timings read: wall time (perf_counter, a steady clock) or, with --cpu-time, this
# thread's CPU time, as cher-bench's --cpu-time
clock = time.perf_counter


def median_seconds_per_call(fn, min_time_s, repetitions):
    """Warm-up of a tenth of the budget, then `repetitions` equal runs; the median per call."""
    warmup_s = max(0.02, 0.1 * min_time_s)
    calls = 0
    start = clock()
    while True:
        fn()
        calls += 1
        elapsed = clock() - start
        if elapsed >= warmup_s:
            break
    per_call = elapsed / calls
    n = max(1, int(min_time_s / repetitions / max(per_call, 1e-9)))
    seconds = []
    for _ in range(repetitions):
        start = clock()
        for _ in range(n):
            fn()
        seconds.append((clock() - start) / n)
    return statistics.median(seconds)


class TanhScaled(torch.nn.Module):
    """low + (tanh(z) + 1)/2·(high − low), as cher's kTanhScaled output."""

    def __init__(self, low, high):
        super().__init__()
        self.register_buffer("center", (high + low) / 2)
        self.register_buffer("scale", (high - low) / 2)

    def forward(self, z):
        return self.center + self.scale * torch.tanh(z)


def mlp(input_dim, output_dim, tanh_scaled):
    layers = [torch.nn.Linear(input_dim, 256), torch.nn.ReLU(),
              torch.nn.Linear(256, 256), torch.nn.ReLU(),
              torch.nn.Linear(256, output_dim)]
    if tanh_scaled:
        layers.append(TanhScaled(-torch.ones(output_dim), torch.ones(output_dim)))
    return torch.nn.Sequential(*layers)


IMAGE_SIDE = 32
IMAGE_FLAT = 129


class ImageMlp(torch.nn.Module):
    """cher's MLP with an image encoder (and h-baselines' conv model): three 16-filter 5x5
    stride-2 convolutions with ReLU on a 32x32 RGB image, flattened and divided by its size,
    concatenated with the other inputs, then the 256-256 MLP."""

    def __init__(self, output_dim, tanh_scaled):
        super().__init__()
        self.conv = torch.nn.Sequential(
            torch.nn.Conv2d(3, 16, 5, stride=2, padding=2), torch.nn.ReLU(),
            torch.nn.Conv2d(16, 16, 5, stride=2, padding=2), torch.nn.ReLU(),
            torch.nn.Conv2d(16, 16, 5, stride=2, padding=2), torch.nn.ReLU())
        self.mlp = mlp(16 * 4 * 4 + IMAGE_FLAT, output_dim, tanh_scaled)

    def forward(self, x):
        image = x[:, :3 * IMAGE_SIDE * IMAGE_SIDE].reshape(-1, IMAGE_SIDE, IMAGE_SIDE, 3)
        features = self.conv(image.permute(0, 3, 1, 2)).flatten(1) / 256.0
        return self.mlp(torch.cat([features, x[:, 3 * IMAGE_SIDE * IMAGE_SIDE:]], 1))


IMAGE_INPUT = 3 * IMAGE_SIDE * IMAGE_SIDE + IMAGE_FLAT


def updates_per_second(net, input_dim, output_dim, batch, min_time_s, repetitions, bf16=False):
    """zero_grad, forward, backward from a fixed dL/doutput, Adam step: as cher's rows. With bf16
    the forward runs under torch.autocast to bfloat16 (every Linear, the output layer's too, where
    cher keeps its output layer float), the parameters and Adam float, as cher's _bf16 rows."""
    optimizer = torch.optim.Adam(net.parameters(), lr=3e-4)
    x = torch.randn(batch, input_dim)
    grad_output = torch.randn(batch, output_dim) / batch

    def step():
        optimizer.zero_grad()
        out = net(x)
        out.backward(grad_output)
        optimizer.step()

    def step_bf16():
        optimizer.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = net(x)
        out.float().backward(grad_output)
        optimizer.step()

    return 1.0 / median_seconds_per_call(step_bf16 if bf16 else step, min_time_s, repetitions)


def nn_suite(min_time_s, repetitions):
    rows = []
    actor = mlp(STATE_DIM, ACTION_DIM, True)
    state = torch.randn(1, STATE_DIM)

    def infer():
        with torch.no_grad():
            actor(state)

    print("torch_reference nn: actor_infer_b1", file=sys.stderr)
    rows.append(("actor_infer_b1", median_seconds_per_call(infer, min_time_s, repetitions) * 1e6,
                 "us"))
    image_actor = ImageMlp(ACTION_DIM, True)
    image_state = torch.rand(1, IMAGE_INPUT)

    def image_infer():
        with torch.no_grad():
            image_actor(image_state)

    print("torch_reference nn: image_actor_infer_b1", file=sys.stderr)
    rows.append(("image_actor_infer_b1",
                 median_seconds_per_call(image_infer, min_time_s, repetitions) * 1e6, "us"))
    print("torch_reference nn: image_critic_fwd_bwd_adam_b128", file=sys.stderr)
    rows.append(("image_critic_fwd_bwd_adam_b128",
                 updates_per_second(ImageMlp(1, False), IMAGE_INPUT, 1, 128, min_time_s,
                                    repetitions), "per_s"))
    for batch in (128, 256):
        for name, input_dim, output_dim, tanh_scaled in (
                ("critic", STATE_DIM + ACTION_DIM, 1, False),
                ("actor", STATE_DIM, ACTION_DIM, True)):
            row = f"{name}_fwd_bwd_adam_b{batch}"
            print(f"torch_reference nn: {row}", file=sys.stderr)
            net = mlp(input_dim, output_dim, tanh_scaled)
            rows.append((row, updates_per_second(net, input_dim, output_dim, batch, min_time_s,
                                                 repetitions), "per_s"))
            if name == "critic" and batch == 128:
                print(f"torch_reference nn: {row}_bf16", file=sys.stderr)
                rows.append((f"{row}_bf16", updates_per_second(
                    net, input_dim, output_dim, batch, min_time_s, repetitions, bf16=True),
                    "per_s"))
    return rows


def set_threads(threads):
    """torch's intra-op threads and, where torch calls OpenBLAS, OpenBLAS's own pool: the pthread
    build Debian ships keeps its pool apart from torch.set_num_threads."""
    torch.set_num_threads(threads)
    import ctypes
    for path in loaded_blas():
        if "libopenblas" in os.path.basename(path):
            ctypes.CDLL(path).openblas_set_num_threads(threads)


def learner_suite(min_time_s, repetitions, thread_counts=None):
    """The learning core's peer (torch_learner.py) at 1 and 2 threads, or the counts
    --learner-threads names, as cher-bench learner."""
    global clock
    import torch_learner
    rows = []
    cpus = len(os.sched_getaffinity(0))
    if thread_counts is not None and max(thread_counts) > cpus:
        sys.exit(f"torch_reference: --learner-threads names {max(thread_counts)} threads but this "
                 f"process may run on {cpus} CPU{'' if cpus == 1 else 's'} (its affinity mask)")
    for threads in thread_counts or (1, 2):
        if threads > cpus:
            print(f"torch_reference learner: fewer than {threads} CPUs, no {threads}-thread rows",
                  file=sys.stderr)
            continue
        set_threads(threads)
        saved = clock
        if threads > 1:
            clock = time.perf_counter  # a thread's CPU clock leaves out the other threads' work
        for name, value, unit in torch_learner.learner_suite(min_time_s, repetitions,
                                                             median_seconds_per_call):
            rows.append((f"{name}_{threads}threads", value, unit))
        clock = saved
        set_threads(1)
    return rows


# Suites with a PyTorch peer; other suites' references are measured inside cher-bench.
SUITES = {"nn": nn_suite, "learner": learner_suite}


def loaded_blas():
    """The BLAS/LAPACK shared objects actually mapped into this process."""
    found = set()
    with open("/proc/self/maps") as maps:
        for line in maps:
            path = line.split()[-1] if len(line.split()) >= 6 else ""
            base = os.path.basename(path)
            if "blas" in base or "lapack" in base:
                found.add(os.path.realpath(path))
    return sorted(found)


def openblas_kernels(loaded):
    """OpenBLAS's own report of the kernels it chose (its core name) and its build, if loaded."""
    import ctypes
    for path in loaded:
        if "libopenblas" in os.path.basename(path):
            lib = ctypes.CDLL(path)  # already mapped: the same instance torch calls
            lib.openblas_get_corename.restype = ctypes.c_char_p
            lib.openblas_get_config.restype = ctypes.c_char_p
            return {"openblas_core": lib.openblas_get_corename().decode(),
                    "openblas_config": lib.openblas_get_config().decode()}
    return {"openblas_core": None}


def environment():
    config = torch.__config__.show()
    blas_info = [part.strip().removeprefix("- Build settings: ") for line in config.splitlines() for part in line.split(",")
                 if "BLAS_INFO" in part or "LAPACK_INFO" in part]
    loaded = loaded_blas()
    return {
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "blas_built": blas_info,
        "blas_loaded": loaded,
        **openblas_kernels(loaded),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "(unset)"),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        "python": sys.executable,
        "clock": "thread CPU time" if clock is time.thread_time else "wall time (perf_counter)",
    }


def thread_counts(text):
    """--learner-threads' list as cher-bench reads it: distinct counts of at least 1, sorted."""
    try:
        counts = [int(item) for item in text.split(",")]
    except ValueError:
        counts = []
    if not counts or min(counts) < 1 or len(set(counts)) != len(counts):
        raise argparse.ArgumentTypeError(
            f"thread counts separated by commas, each at least 1 and named once (e.g. 1,2,4), "
            f"got '{text}'")
    return sorted(counts)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", help="all or one of: " + " ".join(SUITES) +
                        " (a suite without a PyTorch peer prints no rows)")
    parser.add_argument("--json", action="store_true", help="JSON instead of CSV")
    parser.add_argument("--min-time", type=float, default=1.0)
    parser.add_argument("--repetitions", type=int, default=5)
    parser.add_argument("--cpu-time", action="store_true",
                        help="time with this thread's CPU clock instead of wall time")
    parser.add_argument("--learner-threads", type=thread_counts, default=None,
                        help="learner: the thread counts to time, e.g. 1,2,4,8 (default 1,2)")
    parser.add_argument("--allow-reference-blas", action="store_true",
                        help="time torch even on the reference BLAS (its figures are not a peer)")
    args = parser.parse_args()
    global clock
    if args.cpu_time:
        clock = time.thread_time
    torch.set_num_threads(1)
    torch.manual_seed(0)
    env = environment()
    print("torch_reference: " + json.dumps(env), file=sys.stderr)
    # the libblas.so.3 torch resolves its products in (the alternative Debian points it to)
    reference = [path for path in env["blas_loaded"] if os.path.basename(path).startswith("libblas")
                 and not any(fast in path for fast in ("openblas", "blis", "mkl"))]
    if reference and not args.allow_reference_blas:
        # on Debian's libblas3 every product is ~30x slower and every ratio against it inflated
        sys.exit(f"torch_reference: torch calls the reference BLAS ({', '.join(reference)}), not an "
                 "optimised one; install libopenblas0-pthread (deploy/cher bench does) or pass "
                 "--allow-reference-blas")
    suites = list(SUITES) if args.suite == "all" else [s for s in [args.suite] if s in SUITES]
    rows = []
    for suite in suites:
        if suite == "learner":
            rows += learner_suite(args.min_time, args.repetitions, args.learner_threads)
        else:
            rows += SUITES[suite](args.min_time, args.repetitions)
    if args.json:
        print(json.dumps({"environment": env,
                          "rows": [{"benchmark": n, "reference": v, "unit": u}
                                   for n, v, u in rows]}, indent=1))
    else:
        print("benchmark,reference,unit")
        for name, value, unit in rows:
            print(f"{name},{value:.6f},{unit}")


if __name__ == "__main__":
    main()
