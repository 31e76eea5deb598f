"""C reference for the SPH pair loops (benchmarks/limit/c/sph_pairs.c): the "what is possible" probe of
docs/performance.md (the C limit).

Builds the C file with gcc -O3 -march=native (or --march) -ffast-math -fopenmp (libmvec for a
vectorised exp), prepares the particle set of docs/performance.md §2 (jittered lattice) sorted by cell,
and times the density and force passes (branchy = same control flow as the Taichi
kernels; simd = branch-free, vectorised). Checks both against a cKDTree reference.

  python benchmarks/limit/sph_c.py --n 100000 --dtype f64 --kernel gauss
  python benchmarks/limit/sph_c.py --n 1000000 --dtype f32 --kernel cubic --vecwidth 512
  python benchmarks/limit/sph_c.py --march x86-64 --vecwidth 128   # SSE2 only: what Taichi's JIT targets
                                        # on a CPU its LLVM 15 does not know (docs/performance.md §2l)

The shared library is built in the temp dir (tisph_limit_build/), never inside the repository.
"""
import argparse
import ctypes
import json
import math
import os
import subprocess
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
p = argparse.ArgumentParser()
p.add_argument("--n", type=int, default=100000)
p.add_argument("--dtype", default="f64", choices=["f32", "f64"])
p.add_argument("--kernel", default="gauss", choices=["gauss", "cubic"])
p.add_argument("--threads", type=int, default=2)
p.add_argument("--reps", type=int, default=0)
p.add_argument("--vecwidth", type=int, default=512, choices=[128, 256, 512])
p.add_argument("--march", default="native", help="gcc -march (native: this CPU; x86-64: SSE2, the baseline)")
p.add_argument("--hfac", type=float, default=1.2)
p.add_argument("--out", default=None)
args = p.parse_args()

FT = np.float32 if args.dtype == "f32" else np.float64
GAUSS = args.kernel == "gauss"
import tempfile  # noqa: E402

bdir = os.path.join(tempfile.gettempdir(), "tisph_limit_build")
os.makedirs(bdir, exist_ok=True)
so = os.path.join(bdir, f"sph_pairs2_{args.dtype}_{args.kernel}_v{args.vecwidth}_{args.march}.so")
src = os.path.join(HERE, "c", "sph_pairs.c")
flags = ["-O3", f"-march={args.march}", "-mtune=native", f"-mprefer-vector-width={args.vecwidth}", "-ffast-math",
         "-fopenmp", "-fPIC", "-shared", f"-DGAUSS={int(GAUSS)}"]
flags += ["-DREAL=float", "-DUSE_FLOAT"] if args.dtype == "f32" else ["-DREAL=double"]
flags += [f"-DVL={(args.vecwidth // (32 if args.dtype == 'f32' else 64))}"]
if not os.path.exists(so) or os.path.getmtime(so) < os.path.getmtime(src):
    subprocess.run(["gcc", *flags, src, "-o", so, "-lmvec", "-lm"], check=True)
os.environ["OMP_NUM_THREADS"] = str(args.threads)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # no spinning: keeps CPU-time figures honest under contention
lib = ctypes.CDLL(so)

N_side = int(round(math.sqrt(args.n)))
N = N_side * N_side
dx = 1.0 / N_side
h = args.hfac * dx
R = 3.0 * h if GAUSS else 2.0 * h
nc = max(1, int(math.floor(1.0 / R)))
gamma = 5.0 / 3.0
w_norm = 1.0 / (math.pi * h * h) if GAUSS else 10.0 / (7.0 * math.pi * h * h)

real = ctypes.c_float if args.dtype == "f32" else ctypes.c_double


class Params(ctypes.Structure):
    _fields_ = [(k, real) for k in ("R2", "inv_h2", "inv_h", "w_norm", "h", "eps", "alpha", "beta", "gamma", "inv_cs")] + [("nc", ctypes.c_int)]


P = Params(R * R, 1 / h ** 2, 1 / h, w_norm, h, 0.01 * h * h, 1.0, 2.0, gamma, float(nc), nc)

rng = np.random.default_rng(12345)
ii, jj = np.meshgrid(np.arange(N_side), np.arange(N_side), indexing="xy")
pos = np.stack([(ii.ravel() + 0.5) * dx, (jj.ravel() + 0.5) * dx], axis=1)
pos += rng.uniform(-0.2, 0.2, size=pos.shape) * dx
vel = rng.uniform(-0.1, 0.1, size=pos.shape)
uu = 1.0 + rng.uniform(-0.05, 0.05, N)
# sort by cell (row-major cells), same as the sorted Taichi state
cxy = np.clip((pos * nc).astype(int), 0, nc - 1)
cid = cxy[:, 1] * nc + cxy[:, 0]
o = np.argsort(cid, kind="stable")
pos, vel, uu, cid = pos[o], vel[o], uu[o], cid[o]
start = np.zeros(nc * nc + 1, np.int32)
start[1:] = np.cumsum(np.bincount(cid, minlength=nc * nc))

PAD = 16  # readable padding after n for the simdpad variants (values are finite, lanes masked)
A = {k: np.concatenate([np.ascontiguousarray(v, FT), np.full(PAD, 10.0, FT)]) for k, v in
     dict(x=pos[:, 0], y=pos[:, 1], vx=vel[:, 0], vy=vel[:, 1], u=uu, m=np.full(N, dx * dx)).items()}
out = {k: np.ones(N + PAD, FT) for k in ("rho", "pr", "cs", "ax", "ay", "dudt", "mumax")}


def ptr(a):
    return a.ctypes.data_as(ctypes.c_void_p)


def dens(fn):
    fn(ctypes.c_int(N), ptr(A["x"]), ptr(A["y"]), ptr(A["m"]), ptr(A["u"]), ptr(start), ctypes.byref(P),
       ptr(out["rho"]), ptr(out["pr"]), ptr(out["cs"]))


def force(fn):
    fn(ctypes.c_int(N), ptr(A["x"]), ptr(A["y"]), ptr(A["vx"]), ptr(A["vy"]), ptr(A["m"]), ptr(out["rho"]), ptr(out["pr"]),
       ptr(out["cs"]), ptr(start), ctypes.byref(P), ptr(out["ax"]), ptr(out["ay"]), ptr(out["dudt"]), ptr(out["mumax"]))


# neighbour count and a float64 cKDTree reference (on the same sorted state)
from scipy.spatial import cKDTree  # noqa: E402

pairs_u = cKDTree(pos).query_pairs(R, output_type="ndarray")
npairs = 2 * len(pairs_u)


def reference():
    I, J = pairs_u[:, 0], pairs_u[:, 1]
    d = pos[I] - pos[J]
    r2 = (d * d).sum(1)
    m = np.full(N, dx * dx)
    if GAUSS:
        w = w_norm * np.exp(-r2 / h ** 2); f = -2 / h ** 2 * w; w0 = w_norm
    else:
        r = np.sqrt(r2); q = r / h
        w = w_norm * np.where(q < 1, 1 - 1.5 * q * q + 0.75 * q ** 3, 0.25 * (2 - q) ** 3)
        f = np.where(q < 1, w_norm / h ** 2 * (2.25 * q - 3), -0.75 * w_norm / h * (2 - q) ** 2 / r); w0 = w_norm
    rho = m * w0 + np.bincount(I, m[J] * w, minlength=N) + np.bincount(J, m[I] * w, minlength=N)
    Pp = (gamma - 1) * rho * uu
    prs = Pp / rho ** 2; cs = np.sqrt(gamma * Pp / rho)
    g = f[:, None] * d
    dv = vel[I] - vel[J]
    vr = (dv * d).sum(1)
    mu = np.minimum(vr, 0) * h / (r2 + 0.01 * h * h)
    Pi = (-0.5 * (cs[I] + cs[J]) * mu + 2.0 * mu * mu) / (0.5 * (rho[I] + rho[J]))
    coef = prs[I] + prs[J] + Pi
    ax = np.bincount(I, -(m[J] * coef) * g[:, 0], minlength=N) + np.bincount(J, (m[I] * coef) * g[:, 0], minlength=N)
    dvg = (dv * g).sum(1)
    du = np.bincount(I, m[J] * (prs[I] + 0.5 * Pi) * dvg, minlength=N) + np.bincount(J, m[I] * (prs[J] + 0.5 * Pi) * dvg, minlength=N)
    return rho, ax, du


rho_ref, ax_ref, du_ref = reference()
res = dict(code="C", n=N, dtype=args.dtype, kernel=args.kernel, threads=args.threads, vecwidth=args.vecwidth,
           omp_threads=lib.n_threads(), nb_per_particle=npairs / N, flags=" ".join(flags))
reps = args.reps or max(3, min(20, int(2e8 / npairs)))
for variant in ("branchy", "simd", "simdpad"):
    fd = getattr(lib, f"density_{variant}")
    ff = getattr(lib, f"force_{variant}")
    dens(fd); force(ff)
    td, tf, cd, cf = [], [], [], []
    for _ in range(reps):
        t0 = time.perf_counter(); c0 = time.process_time()
        dens(fd)
        t1 = time.perf_counter(); c1 = time.process_time()
        force(ff)
        t2 = time.perf_counter(); c2 = time.process_time()
        td.append(t1 - t0); tf.append(t2 - t1); cd.append(c1 - c0); cf.append(c2 - c1)
    err_rho = float(np.abs(out["rho"][:N] - rho_ref).max() / np.abs(rho_ref).max())
    err_ax = float(np.abs(out["ax"][:N] - ax_ref).max() / np.abs(ax_ref).max())
    err_du = float(np.abs(out["dudt"][:N] - du_ref).max() / np.abs(du_ref).max())
    res[variant] = dict(t_density_ms_min=1e3 * min(td), t_force_ms_min=1e3 * min(tf),
                        density_Mpairs_s=npairs / min(td) / 1e6, force_Mpairs_s=npairs / min(tf) / 1e6,
                        force_Mpairs_per_cpu_s=npairs / float(np.median(cf)) / 1e6,
                        density_Mpairs_per_cpu_s=npairs / float(np.median(cd)) / 1e6,
                        relerr_vs_ref=dict(rho=err_rho, ax=err_ax, dudt=err_du))
with open("/proc/loadavg") as fh:
    res["loadavg"] = fh.read().split()[0]
line = json.dumps(res)
print(line)
if args.out:
    with open(args.out, "a") as fh:
        fh.write(line + "\n")
