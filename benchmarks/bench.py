#!/usr/bin/env python
"""promp side by side with movement_primitives 0.9.1 and mp_pytorch 0.1.4, in one process.

Run (from the repository root, in an environment with the ``bench`` extra)::

    python benchmarks/bench.py                                   # all sizes, 1 and default threads
    python benchmarks/bench.py --sizes small,medium --threads 1
    python benchmarks/bench.py --write-docs docs/benchmarks.md --save-json bench.json
    python benchmarks/bench.py --from-json bench.json --write-docs docs/benchmarks.md

Every thread setting runs in its own child process (this script re-executes itself): with
``--threads 1`` the child gets ``OMP/MKL/OPENBLAS/NUMEXPR/VECLIB_MAXIMUM_THREADS=1`` in its
environment before numpy is imported, and calls ``torch.set_num_threads(1)``; ``default`` removes
those variables. Within a child all libraries run on the same synthetic demonstrations
(``make_data``, copied from the peers' reference benchmark ``shared/peers/bench_reference.py``).

Rows
    promp        promp, EM learner with prior (the default ``ProMP.fit``); (b)-(g) use this model
    promp-2s     promp, ``method="two_stage"`` (fit only)
    mprim        movement_primitives ``ProMP.imitate`` (EM); skipped when its dense
                 ``N (D T)^2`` matrix would not fit in ``--max-mem-gb`` (large: 78 GB)
    mprim-ls     movement_primitives' fastest fit: ``weights()`` per demo + ``np.mean/np.cov``;
                 at sizes where ``imitate`` is skipped the mprim (b)-(f) cells use this model
    mpt64/mpt32  mp_pytorch ``ProMP`` in float64 / float32; the fit includes the user-side mean,
                 covariance and jittered Cholesky (mp_pytorch learns per-demo weights only)
Operations
    (a) fit from N demos; (b) per-step (q, qd) mean and covariance; (c) full cross-time position
    covariance (D T x D T); (d) condition on one via-point (all DoFs, exact) at t = 0.5, the
    same call repeated (promp reuses the target-independent part of the update: online goal
    adaptation); (d') the same with nothing reused (promp forgets it before each call; the
    peers reuse nothing, so their (d') is their (d)); (e) the same for 1000 different targets
    (promp: one batched call, nothing reused; mprim: a loop); (f) sample
    1000 trajectories; (g) feedback-controller gains + 1000 closed-loop rollouts (promp only).

Timing follows the reference: ``time.perf_counter``; a first call under 5 s is a warm-up,
followed by up to 51 (first call < 10 ms), 7 (< 1 s) or 3 timed runs within ``--budget-s`` (the
reference takes 7 or 3; a median of 7 calls of ~100 us moved by 2x between runs); a slower op counts
its first run and repeats while the budget allows (at most 3); the cell is the median. Peak
memory is the growth of the resident set during the first call (``/proc/self/clear_refs`` +
``VmHWM``, Linux).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SIZES = {
    # tiny: the per-call cost of online use (re-conditioning on each observation, issue 14)
    "tiny": {"N": 20, "D": 2, "T": 100, "K": 10},
    "small": {"N": 20, "D": 1, "T": 100, "K": 20},
    "medium": {"N": 50, "D": 7, "T": 500, "K": 25},
    "large": {"N": 200, "D": 7, "T": 1000, "K": 50},
}
T_VIA = 0.5
N_COND = 1000
N_SAMPLES = 1000
N_ROLLOUTS = 1000
THREAD_VARS = (
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)
OPS = [
    ("fit", "(a) fit"),
    ("traj", "(b) per-step mean+cov"),
    ("fullcov", "(c) full position cov"),
    ("cond1", "(d) condition x1"),
    ("cond1cold", "(d') condition x1, nothing reused"),
    ("cond1000", f"(e) condition x{N_COND}"),
    ("sample", f"(f) sample x{N_SAMPLES}"),
    ("control", f"(g) gains + {N_ROLLOUTS} rollouts"),
]
LIBS = ["promp", "promp-2s", "mprim", "mprim-ls", "mpt64", "mpt32"]
PEERS = ["mprim", "mprim-ls", "mpt64", "mpt32"]
ROOT = Path(__file__).resolve().parents[1]


def _parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--threads", default="both", choices=["1", "default", "both"])
    ap.add_argument(
        "--sizes",
        default="tiny,small,medium,large",
        help="comma-separated subset of " + ",".join(SIZES),
    )
    ap.add_argument(
        "--max-mem-gb",
        type=float,
        default=16.0,
        help="skip an op whose predicted allocation exceeds this (GB)",
    )
    ap.add_argument("--budget-s", type=float, default=15.0, help="time budget per op for repeats")
    ap.add_argument("--write-docs", metavar="PATH", help="write the markdown report to PATH")
    ap.add_argument("--save-json", metavar="PATH", help="save the raw results as JSON")
    ap.add_argument(
        "--from-json", metavar="PATH", help="render a saved JSON result instead of measuring"
    )
    ap.add_argument("--child", metavar="JSON", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    for s in args.sizes.split(","):
        if s not in SIZES:
            ap.error(f"unknown size {s!r}; choose from {', '.join(SIZES)}")
    return args


# ------------------------------------------------------------------------------ measuring
def _vm(key: str) -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _reset_peak() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def measure(fn, budget_s: float):
    """``(median seconds, timed runs, peak RSS growth in bytes, last result)`` (the reference's)."""
    import numpy as np

    base = _vm("VmRSS")
    _reset_peak()
    t0 = time.perf_counter()
    res = fn()
    first = time.perf_counter() - t0
    peak = max(_vm("VmHWM") - base, 0)
    times: list[float] = []
    spent = first
    if first < 5.0:  # the first call is a warm-up (page faults, thread pools)
        # sub-10 ms ops: 51 runs, since a median of 7 single calls of ~100 us moves by 2x
        # between runs of the script (measured on the tiny size)
        max_runs = 51 if first < 0.01 else 7 if first < 1.0 else 3
        while len(times) < max_runs and (not times or spent + first < budget_s):
            del res
            t0 = time.perf_counter()
            res = fn()
            dt = time.perf_counter() - t0
            times.append(dt)
            spent += dt
    else:  # slow: the first run counts; repeat while the budget allows (at most 3 runs)
        times.append(first)
        while len(times) < 3 and spent + first < budget_s:
            del res
            t0 = time.perf_counter()
            res = fn()
            dt = time.perf_counter() - t0
            times.append(dt)
            spent += dt
    return float(np.median(times)), len(times), peak, res


def make_data(N, D, T, seed=0):  # noqa: N803 - copied verbatim from the peers' reference
    """Smooth random demos: shared sinusoid shape + per-demo random amplitudes/phases/offsets,
    correlated across DoFs through a shared latent, plus small smooth noise."""
    import numpy as np

    r = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, T)
    Y = np.zeros((N, T, D))  # noqa: N806
    base_amp = r.uniform(0.5, 1.5, (D, 3))
    base_ph = r.uniform(0, np.pi, (D, 3))
    mix = r.normal(0, 1, (D, 2))
    for n in range(N):
        z = r.normal(0, 1, 2)
        for d in range(D):
            y = np.zeros(T)
            for i in range(3):
                a = base_amp[d, i] * (1 + 0.15 * r.normal() + 0.1 * (mix[d] @ z))
                ph = base_ph[d, i] + 0.2 * r.normal()
                y += a * np.sin((i + 1) * np.pi * t + ph) / (i + 1)
            y += 0.2 * (mix[d] @ z) + 0.05 * r.normal()
            Y[n, :, d] = y
    return t, Y


def machine_yardstick() -> tuple[float, float]:
    """The machine's speed now: a 1-call (1500 x 1500) dgemm in GFLOP/s, a 56 MB copy in GB/s."""
    import numpy as np

    a = np.random.default_rng(0).standard_normal((1500, 1500))
    a @ a
    t0 = time.perf_counter()
    a @ a
    gemm_gflops = 2 * 1500**3 / (time.perf_counter() - t0) / 1e9
    big = np.ones(7 * 10**6)
    np.copy(big)
    t0 = time.perf_counter()
    np.copy(big)
    copy_gbs = 2 * big.nbytes / (time.perf_counter() - t0) / 1e9
    return gemm_gflops, copy_gbs


# --------------------------------------------------------------------------- the child run
def _child(args: argparse.Namespace) -> None:
    if args.threads == "1":  # already in the environment (parent); repeated for direct calls
        for v in THREAD_VARS:
            os.environ[v] = "1"
    import logging
    import warnings

    import numpy as np

    try:
        import promp
    except ImportError:  # run from a checkout without installing
        sys.path.insert(0, str(ROOT / "src"))
        import promp
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")

    peers: dict[str, object] = {}
    versions = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "promp": promp.__version__,
    }
    try:
        import torch

        if args.threads == "1":
            torch.set_num_threads(1)
        versions["torch"] = torch.__version__
        peers["torch"] = torch
    except ImportError:
        torch = None
    try:
        import movement_primitives
        from movement_primitives.promp import ProMP as MPrimProMP

        versions["movement_primitives"] = movement_primitives.__version__
        peers["mprim"] = MPrimProMP
    except ImportError:
        MPrimProMP = None  # noqa: N806
    if torch is not None:
        try:
            import mp_pytorch
            from mp_pytorch.mp import MPFactory

            versions["mp_pytorch"] = getattr(mp_pytorch, "__version__", "?")
            peers["mpt"] = MPFactory
        except ImportError:
            MPFactory = None  # noqa: N806
    else:
        MPFactory = None  # noqa: N806

    gemm_gflops, copy_gbs = machine_yardstick()  # machine context for the physical bounds
    try:
        import torch as _t

        torch_threads = _t.get_num_threads()
    except ImportError:
        torch_threads = None
    out = {
        "threads": args.threads,
        "meta": {
            "versions": versions,
            "cpu_count": os.cpu_count(),
            "torch_threads": torch_threads,
            "machine": platform.machine(),
            "processor": _cpu_name(),
            "gemm_gflops": gemm_gflops,
            "copy_gbs": copy_gbs,
            "max_mem_gb": args.max_mem_gb,
            "budget_s": args.budget_s,
            "loadavg_start": _loadavg(),
        },
        "sizes": {},
    }
    for name in args.sizes.split(","):
        print(f"[threads={args.threads}] size {name} ...", file=sys.stderr, flush=True)
        out["sizes"][name] = _run_size(args, np, promp, torch, MPrimProMP, MPFactory, **SIZES[name])
        out["meta"]["loadavg_end"] = _loadavg()
        with open(args.child, "w") as f:  # partial results survive a crash at a later size
            json.dump(out, f)


def _loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _run_size(args, np, promp, torch, MPrimProMP, MPFactory, N, D, T, K):  # noqa: N803
    t, Y = make_data(N, D, T)  # noqa: N806
    demo_mean = Y.mean(0)
    demo_std = Y.std(0, ddof=1)
    iv = int(np.argmin(np.abs(t - T_VIA)))
    tv = float(t[iv])
    y_target = demo_mean[iv] + 0.5 * demo_std[iv]
    rng = np.random.default_rng(1)
    targets = demo_mean[iv][None] + demo_std[iv][None] * rng.standard_normal((N_COND, D))
    budget, maxmem = args.budget_s, args.max_mem_gb * 1e9
    cells: dict[str, dict[str, object]] = {lib: {} for lib in LIBS}
    notes: list[str] = []

    def rec(lib, op, fn):
        s, n, pk, res = measure(fn, budget)
        cells[lib][op] = {"t": s, "n": n, "peak": pk}
        return res

    def note(lib, op, text):
        cells[lib][op] = {"note": text}

    # ------------------------------------------------------------------ promp
    # the peers' basis: centres linspace(0, 1, K), variance h = -1 / (8 K^2 ln 0.7)
    basis = promp.GaussianBasis(K, width=-1.0 / (8.0 * K**2 * np.log(0.7)))
    dt = float(t[1] - t[0])
    p = rec("promp", "fit", lambda: promp.ProMP.fit(Y, basis, dt=dt))
    rec("promp-2s", "fit", lambda: promp.ProMP.fit(Y, basis, dt=dt, method="two_stage"))
    for op, _ in OPS[1:]:
        note("promp-2s", op, "as promp")
    tr = rec("promp", "traj", lambda: p.trajectory(t))
    m_rmse = float(np.sqrt(np.mean((tr.position_mean - demo_mean) ** 2)))
    notes.append(
        f"promp (a) EM: {p.fit_info.n_iter} iterations, converged="
        f"{p.fit_info.converged}; mean RMSE vs demo mean {m_rmse:.3g}"
    )
    del tr
    pred_cov = (D * T) ** 2 * 8
    if pred_cov > maxmem:
        note("promp", "fullcov", f"skip: ~{pred_cov / 1e9:.0f}GB")
    else:
        c = rec("promp", "fullcov", lambda: p.position_cov(t))
        notes.append(
            f"promp (c): exactly symmetric={bool(np.array_equal(c, c.T))}, "
            f"diag min={float(np.diag(c).min()):.3g}"
        )
        del c
    q = rec("promp", "cond1", lambda: p.condition(tv, position=y_target))
    err = float(np.abs(q.mean_positions([tv])[0] - y_target).max())
    notes.append(f"promp (d): |conditioned mean - target| max={err:.2g}")

    def cold(fn):
        # a primitive reuses the target-independent part of an update (gain, covariance) for
        # the same time, DoFs and accuracy; forgetting it before each call times the full one
        def run():
            p.__dict__.pop("_gain_cache", None)
            return fn()

        return run

    rec("promp", "cond1cold", cold(lambda: p.condition(tv, position=y_target)))
    qb = rec("promp", "cond1000", cold(lambda: p.condition(tv, position=targets)))
    single = p.condition(tv, position=targets[-1])
    dev = float(np.abs(qb.weight_mean[-1] - single.weight_mean).max())
    notes.append(
        f"promp (e): batched weight_mean {qb.weight_mean.shape}; |batched - single| max={dev:.2g}"
    )
    del qb, single
    smp = rec("promp", "sample", lambda: p.sample(t, N_SAMPLES, rng=0))
    notes.append(
        f"promp (f): samples {smp.shape}, |sample mean - mean| max="
        f"{float(np.abs(smp.mean(0) - p.mean_positions(t)).max()):.3g}"
    )
    del smp

    def control():
        ctl = promp.FeedbackController.from_trajectory(p.trajectory(t))
        return promp.simulate(ctl, N_ROLLOUTS, rng=0)

    ro = rec("promp", "control", control)
    want = p.trajectory(t)
    sd_ratio = float(
        np.median(
            ro.states[:, :, :D].std(0) / np.sqrt(np.diagonal(want.cov, axis1=1, axis2=2)[:, :D])
        )
    )
    notes.append(
        f"promp (g): rollouts {ro.states.shape}; median rollout/desired position std "
        f"= {sd_ratio:.3f}"
    )
    del ro, want

    # ------------------------------------------------------------------ movement_primitives
    if MPrimProMP is None:
        for lib in ("mprim", "mprim-ls"):
            for op, _ in OPS:
                note(lib, op, "not installed")
    else:
        _run_mprim(
            np,
            MPrimProMP,
            cells,
            notes,
            rec,
            note,
            t,
            Y,
            D,
            K,
            tv,
            y_target,
            targets,
            demo_mean,
            maxmem,
        )
    # ------------------------------------------------------------------ mp_pytorch
    for lib, dtype_name in (("mpt64", "float64"), ("mpt32", "float32")):
        if MPFactory is None:
            for op, _ in OPS:
                note(lib, op, "not installed")
            continue
        _run_mpt(
            np,
            torch,
            MPFactory,
            cells,
            notes,
            rec,
            note,
            lib,
            getattr(torch, dtype_name),
            t,
            Y,
            D,
            K,
            demo_mean,
            maxmem,
        )
    return {"params": {"N": N, "D": D, "T": T, "K": K}, "cells": cells, "notes": notes}


def _run_mprim(
    np,
    MPrimProMP,
    cells,
    notes,
    rec,
    note,
    t,
    Y,
    D,
    K,
    tv,
    y_target,  # noqa: N803
    targets,
    demo_mean,
    maxmem,
):
    N, T = Y.shape[0], Y.shape[1]  # noqa: N806
    pred_h = N * (D * T) ** 2 * 8
    p_em = None
    if pred_h > maxmem:
        note("mprim", "fit", f"infeasible: needs ~{pred_h / 1e9:.0f} GB")
        notes.append(
            f"mprim (a) imitate skipped: it stores a dense (D*T)^2 matrix per demo, "
            f"N*(D*T)^2*8 B = {pred_h / 1e9:.1f} GB > --max-mem-gb"
        )
    else:

        def fit_em():
            m = MPrimProMP(D, K)
            m.imitate(np.tile(t, (N, 1)), Y.copy())
            return m

        p_em = rec("mprim", "fit", fit_em)

    def fit_ls():
        m = MPrimProMP(D, K)
        w = np.stack([m.weights(t.copy(), Y[n]) for n in range(N)])
        mu = w.mean(0)
        s = np.atleast_2d(np.cov(w.T)) if N > 1 else np.zeros((D * K, D * K))
        m.from_weight_distribution(mu, s)
        return m

    p_ls = rec("mprim-ls", "fit", fit_ls)
    m_rmse = float(np.sqrt(np.mean((p_ls.mean_trajectory(t.copy()) - demo_mean) ** 2)))
    notes.append(f"mprim-ls (a): mean RMSE vs demo mean {m_rmse:.3g}")
    for op, _ in OPS[1:]:
        note("mprim-ls", op, "as mprim")
    p = p_em if p_em is not None else p_ls
    if p_em is None:
        notes.append(
            "mprim (b)-(f) here run on the mprim-ls distribution (same class and "
            "methods), because imitate is infeasible"
        )

    def traj():  # per-step variances only: no cross-DoF or position-velocity covariance
        tt = t.copy()
        return (
            p.mean_trajectory(tt),
            p.var_trajectory(tt),
            p.mean_velocities(tt),
            p.var_velocities(tt),
        )

    pred_cov = (D * T) ** 2 * 8 + (D * K) * (D * T) * 8 * 2
    if pred_cov > maxmem:
        note("mprim", "traj", "skip-mem")
        note("mprim", "fullcov", "skip-mem")
    else:
        rec("mprim", "traj", traj)
        cells["mprim"]["traj"]["partial"] = "variances only (via two full covariances)"
        rec("mprim", "fullcov", lambda: p.cov_trajectory(t.copy()))
    rec("mprim", "cond1", lambda: p.condition_position(y_target, t=tv, t_max=1.0))
    note("mprim", "cond1cold", "as (d)")
    rec(
        "mprim",
        "cond1000",
        lambda: [p.condition_position(y, t=tv, t_max=1.0).weight_mean for y in targets],
    )
    rec(
        "mprim",
        "sample",
        lambda: p.sample_trajectories(t.copy(), N_SAMPLES, np.random.RandomState(0)),
    )
    note("mprim", "control", "n/a")


def _run_mpt(
    np,
    torch,
    MPFactory,
    cells,
    notes,
    rec,
    note,
    lib,
    dtype,
    t,
    Y,
    D,
    K,  # noqa: N803
    demo_mean,
    maxmem,
):
    N, T = Y.shape[0], Y.shape[1]  # noqa: N806
    es = 8 if dtype == torch.float64 else 4
    pred_basis = N * (D * T) * (D * K) * es
    if pred_basis > maxmem:
        for op, _ in OPS:
            note(lib, op, f"skip: ~{pred_basis / 1e9:.0f} GB")
        return

    def make():
        return MPFactory.init_mp(
            mp_type="promp",
            mp_args={"num_basis": K, "basis_bandwidth_factor": 2, "num_basis_outside": 0},
            num_dof=D,
            tau=1.0,
            delay=0.0,
            dtype=dtype,
        )

    def fit():
        # mp_pytorch learns per-demo weights only: mean, covariance and a Cholesky factor (with
        # jitter: the sample covariance is singular when N <= D*K) are user code
        mp = make()
        times = torch.as_tensor(np.tile(t, (N, 1)), dtype=dtype)
        w = mp.learn_mp_params_from_trajs(times, torch.as_tensor(Y, dtype=dtype))["params"]
        mu = w.mean(0)
        s = torch.atleast_2d(torch.cov(w.T)) if N > 1 else torch.zeros(D * K, D * K, dtype=dtype)
        eps = 1e-8 * float(torch.diagonal(s).mean()) + 1e-12
        for _ in range(8):
            lc, info = torch.linalg.cholesky_ex(s + eps * torch.eye(s.shape[0], dtype=dtype))
            if int(info) == 0:
                break
            eps *= 10
        mp.update_inputs(times=torch.as_tensor(t, dtype=dtype), params=mu, params_L=lc)
        return mp, mu, lc

    mp, mu, lc = rec(lib, "fit", fit)
    tt = torch.as_tensor(t, dtype=dtype)

    def traj():  # positions, per-step position std, finite-difference velocities (no vel cov)
        mp.update_inputs(times=tt, params=mu, params_L=lc)  # clears the caches
        return mp.get_traj_pos(), mp.get_traj_pos_std(), mp.get_traj_vel()

    def fullcov():
        mp.update_inputs(times=tt, params=mu, params_L=lc)
        return mp.get_traj_pos_cov()

    def sample():
        mp.update_inputs(times=tt, params=mu, params_L=lc)
        return mp.sample_trajectories(num_smp=N_SAMPLES)

    pos = rec(lib, "traj", traj)[0]
    cells[lib]["traj"]["partial"] = "std only, velocity by finite differences"
    notes.append(
        f"{lib} (a): mean RMSE vs demo mean "
        f"{float(np.sqrt(np.mean((pos.double().numpy() - demo_mean) ** 2))):.3g}"
    )
    del pos
    rec(lib, "fullcov", fullcov)
    note(lib, "cond1", "n/a")
    note(lib, "cond1cold", "n/a")
    note(lib, "cond1000", "n/a")
    rec(lib, "sample", sample)
    note(lib, "control", "n/a")


# ------------------------------------------------------------------------------- rendering
def fmt_t(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.0f} us"
    if s < 1.0:
        return f"{s * 1e3:.1f} ms"
    return f"{s:.2f} s"


def fmt_b(b: float) -> str:
    if b < 1e6:
        return "<1MB"
    if b < 1e9:
        return f"{b / 1e6:.0f}MB"
    return f"{b / 1e9:.1f}GB"


def fmt_x(r: float) -> str:
    return f"{r:.0f}x" if r >= 10 else f"{r:.2g}x"


def _cell(runs: dict, th_list: list[str], size: str, lib: str, op: str) -> str:
    parts, peak, extra = [], None, ""
    for th in th_list:
        c = runs[th]["sizes"].get(size, {}).get("cells", {}).get(lib, {}).get(op)
        if c is None:
            parts.append("-")
        elif "note" in c:
            parts.append(str(c["note"]))
        else:
            parts.append(fmt_t(c["t"]))
            if th == th_list[0]:
                peak = c["peak"]
            if c.get("partial"):
                extra = f" [{c['partial']}]"
    if len(set(parts)) == 1 and not any(p[0].isdigit() for p in parts):
        text = parts[0]
    else:
        text = " / ".join(parts)
    if peak is not None:
        text += f" ({fmt_b(peak)})"
    return text + extra


def _time(runs: dict, th: str, size: str, lib: str, op: str) -> float | None:
    c = runs.get(th, {}).get("sizes", {}).get(size, {}).get("cells", {}).get(lib, {}).get(op)
    if not c or "t" not in c:
        return None
    return float(c["t"])


def _speedups(runs: dict, th_list: list[str], size: str) -> list[str]:
    """Rows of the ratio table: peer time / promp time, per op and thread setting."""
    lines = []
    ops = [("fit", "promp", "(a) fit, EM"), ("fit", "promp-2s", "(a) fit, two-stage")]
    ops += [(op, "promp", label) for op, label in OPS[1:-1]]
    head = "| peer | " + " | ".join(label for _, _, label in ops) + " |"
    lines += [head, "|" + "---|" * (len(ops) + 1)]
    for peer in PEERS:
        row = [peer]
        for op, mine, _ in ops:
            vals = []
            for th in th_list:
                a, b = _time(runs, th, size, mine, op), _time(runs, th, size, peer, op)
                if a is None or b is None:
                    c = (
                        runs.get(th, {})
                        .get("sizes", {})
                        .get(size, {})
                        .get("cells", {})
                        .get(peer, {})
                        .get(op, {})
                    )
                    vals.append(str(c.get("note", "-")) if b is None else "-")
                else:
                    vals.append(fmt_x(b / a))
            row.append(
                vals[0] if len(set(vals)) == 1 and not vals[0][0].isdigit() else " / ".join(vals)
            )
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _headline(runs: dict) -> list[str]:
    th, size = "1", "large"
    if size not in runs.get(th, {}).get("sizes", {}):
        return ["- The large size was not measured with 1 thread in this run: no headline."]

    def t(lib, op):
        return _time(runs, th, size, lib, op)

    def fastest(op):
        cands = [(t(lib, op), lib) for lib in ("mprim", "mpt64", "mpt32") if t(lib, op) is not None]
        return min(cands) if cands else (None, None)

    def verdict(ok):
        return "**met**" if ok else "**not met**"

    out = []
    fit, ls = t("promp", "fit"), t("mprim-ls", "fit")
    peak = runs[th]["sizes"][size]["cells"]["promp"]["fit"]["peak"]
    if fit and ls:
        r = ls / fit
        out.append(
            f"- fit (EM with prior) >= 30x faster than mprim-ls and <= 300 MB peak: "
            f"{fmt_t(fit)} vs {fmt_t(ls)} = {r:.0f}x, peak {fmt_b(peak)}: "
            f"{verdict(r >= 30 and peak <= 300e6)}"
        )
    a, b = t("promp", "cond1000"), t("mprim", "cond1000")
    if a and b:
        out.append(
            f"- condition x{N_COND} >= 1000x faster than movement_primitives: "
            f"{fmt_t(a)} vs {fmt_t(b)} = {b / a:.0f}x: {verdict(b / a >= 1000)}"
        )
    a, (b, who) = t("promp", "sample"), fastest("sample")
    if a and b:
        out.append(
            f"- sample x{N_SAMPLES} >= 25x faster than the fastest peer ({who}): "
            f"{fmt_t(a)} vs {fmt_t(b)} = {b / a:.0f}x: {verdict(b / a >= 25)}"
        )
    a, (b, who) = t("promp", "fullcov"), fastest("fullcov")
    if a and b:
        out.append(
            f"- full covariance >= 2x faster than the fastest peer ({who}): "
            f"{fmt_t(a)} vs {fmt_t(b)} = {b / a:.1f}x: {verdict(b / a >= 2)}"
        )
    a = t("promp", "control")
    if a:
        out.append(
            f"- controller gains + {N_ROLLOUTS} rollouts <= 0.5 s: {fmt_t(a)}: {verdict(a <= 0.5)}"
        )
    return out


def _tiny_targets(runs: dict) -> list[str]:
    th, size = "1", "tiny"
    if size not in runs.get(th, {}).get("sizes", {}):
        return ["- The tiny size was not measured with 1 thread in this run."]
    out = []
    for op, what in (
        ("cond1", "condition x1, repeated (the same time and accuracy, a new target)"),
        ("cond1cold", "condition x1, nothing reused"),
        ("traj", "per-step mean+cov (promp) vs mean+variance (mprim)"),
        ("sample", f"sample x{N_SAMPLES}"),
    ):
        peer = "cond1" if op == "cond1cold" else op  # movement_primitives reuses nothing
        a, b = _time(runs, th, size, "promp", op), _time(runs, th, size, "mprim", peer)
        if a and b:
            ok = "**met**" if b >= a else "**not met**"
            out.append(
                f"- {what} at least as fast as movement_primitives: {fmt_t(a)} vs {fmt_t(b)} "
                f"= {b / a:.2g}x: {ok}"
            )
    return out


def _bounds(runs: dict) -> list[str]:
    k, d, n = SIZES["large"]["K"], SIZES["large"]["D"], SIZES["large"]["T"]
    nw = d * k
    flop_basis = 2 * N_SAMPLES * n * d * k
    flop_w = 2 * N_SAMPLES * nw * nw
    out_mb = N_SAMPLES * n * d * 8 / 1e6
    lines = [
        f"At the large size, sampling {N_SAMPLES} trajectories is {flop_basis / 1e9:.2f} GFLOP "
        f"with the per-DoF structure (each sample's weights times the ({n} x {k}) basis, per "
        f"DoF: 2 * {N_SAMPLES} * {n} * {d} * {k}), plus {flop_w / 1e9:.2f} GFLOP to draw the "
        f"correlated weights (a ({N_SAMPLES} x {nw}) by ({nw} x {nw}) product), and "
        f"{out_mb:.0f} MB written. A dense block-diagonal basis would multiply the first "
        f"term by D = {d}. Conditioning on {N_COND} targets at one time is one gain and one "
        f"matrix product, ({N_COND} x {d}) by ({d} x {nw}): {2 * N_COND * d * nw / 1e6:.1f} MFLOP "
        f"and {N_COND * nw * 8 / 1e6:.1f} MB of posterior means; the shared covariance update "
        f"costs as much as a single conditioning. The full position covariance is "
        f"{(n * d) ** 2 * 8 / 1e6:.0f} MB and {2 * (n * d) ** 2 * k / 1e9:.1f} GFLOP "
        f"((D T)^2 entries, K multiply-adds each).",
    ]
    th = "1"
    if th in runs:
        meta = runs[th]["meta"]
        gf, bw = meta["gemm_gflops"], meta["copy_gbs"]
        lines.append("")
        s = (
            f"This machine, 1 thread: a large dgemm runs at {gf:.0f} GFLOP/s and a memory copy "
            f"at {bw:.1f} GB/s (both measured at the start of the run), so the sampling bound "
            f"(flops at the dgemm rate plus the output at copy speed) is about "
            f"{((flop_basis + flop_w) / (gf * 1e9) + out_mb / 1e3 / bw) * 1e3:.0f} ms"
        )
        a = _time(runs, th, "large", "promp", "sample")
        if a:
            s += (
                f"; promp took {fmt_t(a)} ({(flop_basis + flop_w) / a / 1e9:.0f} GFLOP/s effective)"
            )
        c = _time(runs, th, "large", "promp", "fullcov")
        if c:
            s += (
                f". The full covariance bound is about "
                f"{(2 * (n * d) ** 2 * k / (gf * 1e9) + (n * d) ** 2 * 8 / 1e9 / bw) * 1e3:.0f}"
                f" ms; promp took {fmt_t(c)}"
            )
        lines.append(s + ".")
    return lines


def _load_text(runs: dict, th_list: list[str]) -> str:
    parts = []
    for th in th_list:
        m = runs[th]["meta"]
        if m.get("loadavg_start") and m.get("loadavg_end"):
            parts.append(
                f"{'1 thread' if th == '1' else 'default threads'}: "
                f"{m['loadavg_start'][0]:.1f} at the start, "
                f"{m['loadavg_end'][0]:.1f} at the end"
            )
    return (
        (
            " One-minute load average of the machine during this run: "
            + "; ".join(parts)
            + f" (on {runs[th_list[0]]['meta']['cpu_count']} cores)."
        )
        if parts
        else ""
    )


def render(runs: dict, sizes: list[str]) -> str:
    th_list = [th for th in ("1", "default") if th in runs]
    any_meta = runs[th_list[0]]["meta"]
    v = any_meta["versions"]
    lines = [
        "# Benchmarks: promp side by side with the peers",
        "",
        "Generated by `python benchmarks/bench.py --write-docs docs/benchmarks.md` (see "
        "`benchmarks/README.md`); do not edit by hand.",
        "",
        f"Machine: {any_meta['processor']}, {any_meta['cpu_count']} cores. Python "
        f"{v.get('python')}, numpy {v.get('numpy')}, torch {v.get('torch', '-')}, "
        f"movement_primitives {v.get('movement_primitives', '-')}, mp_pytorch "
        f"{v.get('mp_pytorch', '-')}, promp {v.get('promp')}.",
        "",
        "Each cell: median time with "
        + " / ".join(
            "1 thread"
            if th == "1"
            else f"default threads ({runs[th]['meta']['cpu_count']} cores, torch "
            f"{runs[th]['meta']['torch_threads']} threads)"
            for th in th_list
        )
        + ", then the peak resident-memory growth during the op (first thread setting; "
        "memory already held by the process from earlier operations is not counted again). "
        "`n/a`: the library has no such operation. Rows: `promp` = EM learner with prior (the "
        "default; (b)-(g) use this model), `promp-2s` = two-stage learner, `mprim` = "
        "movement_primitives EM `imitate`, `mprim-ls` = its fastest fit (per-demo "
        "`weights()` + `np.mean`/`np.cov`), `mpt64`/`mpt32` = mp_pytorch in float64/float32.",
        "",
        "What (b) computes differs: promp returns the joint (q, qd) covariance across DoFs at "
        "each step (plus the one-step cross-covariance and the time derivatives the controller "
        "needs); movement_primitives can only give per-step variances, which it takes from two "
        "full covariances; mp_pytorch gives the position std and finite-difference "
        "velocities. (c) is the full (D T x D T) position covariance in every library "
        "(mp_pytorch adds 1e-4 max(diag) to its diagonal).",
        "",
        "All numbers come from one run on one machine. Compare ratios within the run (every "
        "library runs in the same process on the same data, one after the other) rather than "
        "absolute times across runs; the default-thread figures are the most sensitive to other "
        "load on the machine (multi-threaded BLAS on two busy cores can be far slower than one "
        "thread)." + _load_text(runs, th_list),
        "",
    ]
    for size in sizes:
        if not any(size in runs[th]["sizes"] for th in th_list):
            continue
        prm = SIZES[size]
        lines += [
            f"## {size} (N={prm['N']} demos, D={prm['D']} DoFs, T={prm['T']} steps, "
            f"K={prm['K']} basis functions per DoF)",
            "",
        ]
        lines.append("| lib | " + " | ".join(label for _, label in OPS) + " |")
        lines.append("|" + "---|" * (len(OPS) + 1))
        for lib in LIBS:
            lines.append(
                f"| {lib} | "
                + " | ".join(_cell(runs, th_list, size, lib, op) for op, _ in OPS)
                + " |"
            )
        lines += [
            "",
            "How many times faster promp is (peer time / promp time), "
            + " / ".join("1 thread" if th == "1" else "default threads" for th in th_list)
            + ":",
            "",
        ]
        lines += _speedups(runs, th_list, size)
        lines += ["", "Notes (1 thread run):" if "1" in th_list else "Notes:", ""]
        lines += [f"- {n}" for n in runs[th_list[0]]["sizes"].get(size, {}).get("notes", [])]
        lines.append("")
    lines += ["## Targets (tiny size, 1 thread)", ""] + _tiny_targets(runs) + [""]
    lines += ["## Targets (large size, 1 thread)", ""] + _headline(runs) + [""]
    lines += ["## Physical bounds", ""] + _bounds(runs) + [""]
    return "\n".join(lines)


# ------------------------------------------------------------------------------------ main
def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    if args.child:
        _child(args)
        return 0
    sizes = args.sizes.split(",")
    if args.from_json:
        with open(args.from_json) as f:
            runs = json.load(f)
    else:
        runs = {}
        for th in ("1", "default") if args.threads == "both" else (args.threads,):
            env = dict(os.environ)
            for v in THREAD_VARS:
                env.pop(v, None)
                if th == "1":
                    env[v] = "1"
            fd, path = tempfile.mkstemp(suffix=".json")
            os.close(fd)
            cmd = [
                sys.executable,
                str(Path(__file__).resolve()),
                "--child",
                path,
                "--threads",
                th,
                "--sizes",
                args.sizes,
                "--max-mem-gb",
                str(args.max_mem_gb),
                "--budget-s",
                str(args.budget_s),
            ]
            proc = subprocess.run(cmd, env=env, check=False)
            try:
                with open(path) as f:
                    runs[th] = json.load(f)
            except (OSError, ValueError):
                print(f"threads={th}: the child failed (exit {proc.returncode})", file=sys.stderr)
            finally:
                os.unlink(path)
            if proc.returncode:
                print(
                    f"threads={th}: the child exited with {proc.returncode}; results may be "
                    "partial",
                    file=sys.stderr,
                )
        if not runs:
            return 1
        if args.save_json:
            with open(args.save_json, "w") as f:
                json.dump(runs, f, indent=1)
    text = render(runs, sizes)
    print(text)
    if args.write_docs:
        Path(args.write_docs).parent.mkdir(parents=True, exist_ok=True)
        Path(args.write_docs).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
