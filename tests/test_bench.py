"""tisph.studies.bench (issue 5): the Pareto front, the errors it reports for known synthetic profiles, the plans, and
the machinery end to end on tiny sizes (every chart and file written; an absent backend reported as skipped)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tisph.analysis.metrics import pareto_front
from tisph.output.tables import markdown_table, write_csv
from tisph.scene import SCENES_DIR, load_scene
from tisph.studies import bench, bench_problems, run_dir
from tisph.studies.bench_report import against_classic, time_at_error, write_all

FILES = ("results.json", "points.csv", "scaling.csv", "summary.md", "accuracy_vs_time.png", "accuracy_vs_time_p.png",
         "convergence.png", "step_scaling.png", "pass_throughput.png")


def test_pareto_front_of_hand_made_points():
    # Given (time, error) points where some are beaten on both counts, tied, duplicated or not finite,
    pts = [(2, 4), (1, 5), (2, 3), (3, 3), (4, 1), (5, 2), (0.5, 10), (float("nan"), 0.1), (6, 1), (4, 1),
           (7, float("inf"))]
    # Then the front keeps exactly the non-dominated ones, sorted by time with falling error:
    # (2, 4) loses to (2, 3); (3, 3) to (2, 3); (5, 2) and (6, 1) to (4, 1); one (4, 1) of the duplicates stays
    assert pareto_front(pts) == [(0.5, 10), (1, 5), (2, 3), (4, 1)]
    assert pareto_front([]) == []
    assert pareto_front([(3, 2)]) == [(3, 2)]
    # and the time to reach an error is read off the front by log-log interpolation (None outside its range)
    assert time_at_error(pts, 3) == pytest.approx(2.0)
    assert time_at_error(pts, math.sqrt(3 * 1)) == pytest.approx(math.sqrt(2 * 4))
    assert time_at_error(pts, 0.5) is None


def test_against_classic_per_quantity_on_hand_made_fronts():
    # Given classic at three sizes (time 1, 2, 4 s; every L1 0.4, 0.2, 0.1) and a method that takes twice the time
    # at each size with classic's L1(rho), half its L1(p) and a quarter of its L1(v),
    def row(method, k, t, rho, p, v):
        return dict(kind="point", problem="sod", method=method, backend="cpu", fp="f64", n_param=k, n=k,
                    solve_s=t, L1_rho=rho, L1_p=p, L1_v=v)
    err = (0.4, 0.2, 0.1)
    rows = [row("classic", k, 2.0 ** k, e, e, e) for k, e in enumerate(err)]
    rows += [row("m", k, 2.0 ** (k + 1), e, 0.5 * e, 0.25 * e) for k, e in enumerate(err)]
    r = against_classic(rows)[("sod", "m")]
    # Then the L1 ratios at equal N are 1, 0.5 and 0.25, and the time ratios at equal error, read off the two
    # fronts (log-log) at the middle of their common error range: rho 2 (the same error at twice the time), p 1
    # (each of its points lies on classic's front), v 0.5 (it reaches classic's errors one size earlier)
    assert r["rho"] == pytest.approx((1.0, 2.0)) and r["p"] == pytest.approx((0.5, 1.0))
    assert r["v"] == pytest.approx((0.25, 0.5))


def test_tube_errors_of_a_synthetic_profile():
    # Given the exact MG83 solution at t = 0.2 on 1200 points, with rho off by +0.01 and v by -0.02 everywhere
    # and p exact except +5 % within 2 h of the contact (the blip window is 4 h),
    cfg, _, errors, _ = bench_problems.build_mg83(64)
    from tisph.analysis.exact_riemann import ExactRiemann
    ex = ExactRiemann((1.0, 0.0, 1.0), (0.25, 0.0, 0.1795), 1.4)
    x = np.linspace(-0.6, 0.6, 1200)
    rho, v, p = ex.sample(x, 0.2)
    h = np.full_like(x, 0.005)
    near = np.abs(x - ex.wave_positions(0.2)["contact"]) < 2 * 0.005
    st = dict(x=x[:, None], rho=rho + 0.01, p=np.where(near, 1.05 * p, p), v=(v - 0.02)[:, None], h=h, t=0.2)
    # Then the bench reports exactly those errors over the window (-0.4, 0.4), and the blip of +5 %
    e = errors(st)
    inside = (x > -0.4) & (x < 0.4)
    assert e["L1_rho"] == pytest.approx(0.01, rel=1e-9)
    assert e["L1_v"] == pytest.approx(0.02, rel=1e-9)
    assert e["L1_p"] == pytest.approx(np.mean(np.where(near, 0.05 * p, 0.0)[inside]), rel=1e-9)
    assert e["blip_over"] == pytest.approx(0.05, rel=1e-6) and e["blip_under"] == pytest.approx(0.0, abs=1e-12)


def test_implosion_diagonal_errors_of_a_synthetic_profile():
    # Given particles on the diagonal of the quarter box carrying exact_diagonal at t = 0.05 (+0.02 in rho, the
    # velocity split equally on x and y), and off-diagonal particles with nonsense that must be ignored,
    cfg, _, errors, _ = bench_problems.build_implosion(25)
    exact_diagonal = load_scene(SCENES_DIR / "implosion.py").hook("exact_diagonal")
    s = np.linspace(0.001, 0.42, 300)
    rho, v, p = exact_diagonal(cfg, s, 0.05)
    on = np.stack([s, s], axis=1) / np.sqrt(2.0)
    off = on + [0.3 / 25, 0.0]
    st = dict(x=np.concatenate([on, off]), rho=np.concatenate([rho + 0.02, 0 * rho + 9.0]),
              p=np.concatenate([p, 0 * p + 9.0]), v=np.concatenate([np.stack([v, v], 1) / np.sqrt(2.0), 0 * on + 9]),
              h=np.full(600, 0.004), t=0.05)
    # Then L1(rho) = 0.02 and L1(p) = L1(v) = 0 over the window s in (0.05, 0.25)
    e = errors(st)
    assert e["L1_rho"] == pytest.approx(0.02, rel=1e-9)
    assert e["L1_p"] == pytest.approx(0.0, abs=1e-12) and e["L1_v"] == pytest.approx(0.0, abs=1e-12)


def test_implosion_box_errors_against_a_made_up_reference(monkeypatch):
    # Given a grid reference at rest, rho = p = 1 everywhere (standing in for the 301^2 grid of the quarter box at
    # t = 0.2, which takes minutes to compute and has its own tests in test_grid_reference.py), and particles all
    # over the box with rho off by +0.02, p by -0.03 and the velocity (0.03, 0.04) (|v - v_grid| = 0.05),
    xc = (np.arange(21) + 0.5) * (0.3 / 21)
    W = np.stack([np.ones((21, 21)), np.zeros((21, 21)), np.zeros((21, 21)), np.ones((21, 21))])
    monkeypatch.setattr(bench_problems, "implosion_reference", lambda cells, t: (xc, W))
    cfg, init, errors, _ = bench_problems.build_implosion_box(25)
    x = np.asarray(init.x, float)
    st = dict(x=x, m=np.asarray(init.m, float), rho=np.full(len(x), 1.02), p=np.full(len(x), 0.97),
              v=np.tile([0.03, 0.04], (len(x), 1)), h=np.full(len(x), 0.01), t=0.2)
    # Then the bench's implosion-box reports exactly those offsets as L1(rho), L1(p), L1(v), at the scene's t = 0.2
    e = errors(st)
    assert cfg.t_end == 0.2
    assert e["L1_rho"] == pytest.approx(0.02, rel=1e-9) and e["L1_p"] == pytest.approx(0.03, rel=1e-9)
    assert e["L1_v"] == pytest.approx(0.05, rel=1e-9)


def test_implosion_grid_reference_is_kept_in_the_bench_output(monkeypatch, tmp_path):
    # Given the bench told to write under tmp_path (its --out; the worker calls use_grid_cache with it)
    from tisph.analysis import euler_grid
    seen = []
    monkeypatch.setattr(euler_grid, "cached_grid", lambda cells, t, path: seen.append(path) or (None, None, None))
    try:
        bench_problems.use_grid_cache(tmp_path / "out")
        bench_problems.implosion_reference(21, 0.2)
    finally:
        bench_problems.use_grid_cache(run_dir("bench"))
    # Then the grid reference is cached there, never under the working directory's runs/bench/
    assert seen == [str(tmp_path / "out" / "grid_implosion_21_t0.2.npz")]
    assert (tmp_path / "out").is_dir()


def test_studies_write_under_an_untracked_run_directory():
    # Given the studies' default output folders; Then each is runs/<study>/ below the working directory,
    # which .gitignore keeps out of the repository (never a committed folder such as renders/)
    from tisph.studies import pair_throughput, stability
    assert bench.OUT == Path("runs") / "bench"
    assert Path(stability.build_parser().parse_args([]).out) == Path("runs") / "stability"
    assert pair_throughput.OUT.parent == Path("runs") / "pair_throughput"
    ignored = (Path(__file__).resolve().parents[1] / ".gitignore").read_text().split()
    assert "runs/" in ignored


def test_every_problem_has_a_chart_title():
    # Given the bench's problems, Then the report knows each one's title (it orders its panels and tables by them)
    from tisph.studies.bench_report import TITLES
    assert set(bench.PROBLEMS) <= set(TITLES)


def test_plans_span_the_resolutions_and_keep_backends_apart():
    # Every problem has >= 5 sizes in the default plan, spanning >= 1.5 decades in particle number
    for name, (build, _, sizes) in bench.PROBLEMS.items():
        counts = [len(build(n)[1].m) for n in sizes["default"]]
        assert len(counts) >= 5 and counts == sorted(counts), name
        assert math.log10(counts[-1] / counts[0]) >= 1.5, (name, counts)
    plan = bench.PLANS["default"]
    cpu, gpu = (bench.tasks_for(plan, b, "f64", list(bench.PROBLEMS)) for b in ("cpu", "vulkan"))
    # the scaling runs only on the CPU; the 2D problems run every method of the plan
    assert any(t["kind"] == "scaling" for t in cpu) and not any(t["kind"] == "scaling" for t in gpu)
    assert {t["method"] for t in cpu if t.get("problem") == "implosion"} == {"classic", "riemann", "riemann-muscl",
                                                                           "riemann-paper"}


def test_sweep_end_to_end_on_tiny_sizes(tmp_path):
    # Given the quick plan restricted to one problem and method, cpu plus cuda (absent on CI machines),
    out = tmp_path / "bench"
    bench.main(["--quick", "--problems", "mg83", "--methods", "riemann", "--backends", "cpu", "cuda", "--no-peer",
                "--no-scaling", "--out", str(out)])
    # Then every chart and file is written, the charts small enough to embed in a README,
    for name in FILES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
        if name.endswith(".png"):
            assert (out / name).stat().st_size < 200_000
    rows = json.loads((out / "results.json").read_text())
    pts = [r for r in rows if r["kind"] == "point"]
    # one record per size, with finite errors, a median of repeated runs that repeat the first exactly, and
    # the machine load taken before each run
    assert [r["n_param"] for r in pts] == list(bench.PROBLEMS["mg83"][2]["quick"])
    for r in pts:
        assert r["failure"] == "" and r["backend"] == "cpu" and r["fp"] == "f64"
        assert 0 < r["L1_rho"] < 0.05 and np.isfinite([r["L1_p"], r["L1_v"], r["blip_over"]]).all()
        assert r["solve_s"] > 0 and r["setup_s"] > 0 and r["particle_steps_per_s"] > 0 and r["pairs_per_s"] > 0
        assert len(r["runs"]) == r["repeats"] >= 1 and all("loadavg" in x and "pre_busy" in x for x in r["runs"])
        assert r.get("repeat_identical", True)
    # and a backend that does not start is reported as skipped (never run on another arch), PySPH left out
    cuda = [r for r in rows if r.get("backend") == "cuda"]
    assert cuda and (all(r["kind"] == "skipped" and r["reason"] for r in cuda) or
                     all(r["kind"] == "point" for r in cuda))
    text = (out / "summary.md").read_text()
    assert "PySPH column left out: --no-peer" in text and "## Measured points" in text


def test_scaling_records_and_charts(cpu64, tmp_path):
    # Given one tiny scaling run and one sweep point in this process, plus a made-up PySPH point,
    rows = [dict(bench.run_scaling(n, "riemann"), backend="cpu", fp="f64") for n in (300, 700)]
    pt = dict(bench.run_point("implosion", "classic", 11, repeats=2, cap_s=5.0), backend="cpu", fp="f64")
    peer = dict(pt, kind="peer", method="pysph-mpm", problem="implosion", solve_s=2 * pt["solve_s"])
    # Then the step and pass timings are positive and consistent, and every chart is drawn from them
    for r in rows:
        assert r["step_s"] > 0 and r["force_pairs_per_s"] > 0 and r["density_pairs_per_s"] > 0
        assert r["particle_steps_per_s"] == pytest.approx(r["n"] / r["step_s"])
    assert pt["repeats"] == 2 and pt["repeat_identical"]
    text = write_all(tmp_path, rows + [pt, peer])
    for name in FILES:
        assert (tmp_path / name).is_file(), name
    assert "riemann f64" in text and "Time per step against N" in text


def test_tables_are_written_once_for_every_study(tmp_path):
    # Given records with different keys (as the bench's points and the peer's records are),
    recs = [dict(a=1, b=2.5), dict(b=3, c="x")]
    # When they are written as CSV and a Markdown table is built (tisph.output.tables, used by every study),
    text = write_csv(tmp_path / "t.csv", recs).read_text().splitlines()
    # Then the CSV has the union of the keys in first-seen order, empty cells where a record lacks a key,
    assert text == ["a,b,c", "1,2.5,", ",3,x"]
    # and the Markdown table is a header, a rule and one line per row
    assert markdown_table(["a", "b"], [[1, 2], ["x", "y"]]) == ["| a | b |", "|---|---|", "| 1 | 2 |", "| x | y |"]


def test_radial_problems_points_and_peer_column(cpu64, monkeypatch, tmp_path):
    # Given a Noh and a Sedov point in this process (the scenes' metrics as the bench's errors),
    noh = dict(bench.run_point("noh", "riemann", 12, repeats=1, cap_s=5.0), backend="cpu", fp="f64")
    sedov = dict(bench.run_point("sedov", "riemann", 24, repeats=1, cap_s=5.0), backend="cpu", fp="f64")
    # Then they reach the scenes' end times with finite errors: Noh's L1 over r < 0.4 with its centre density and
    # shock radius, Sedov's L1 over radial shells (its particle L1 kept beside) and its energy error
    assert noh["failure"] == "" and noh["t_end"] == 0.6 and np.isfinite([noh["L1_rho"], noh["rho_core"]]).all()
    assert noh["L1_rho"] == noh["L1_rho_particles"] and noh["escaped"] == 0
    assert sedov["failure"] == "" and sedov["L1_rho"] == sedov["L1_rho_bins"] != sedov["L1_rho_particles"]
    assert abs(sedov["energy_error"]) < 1e-3 and abs(sedov["shock_radius_error"]) < 0.3
    # the 3D Sedov step is timed on cpu f64 only, at 47^3 >= 1e5 particles in the default plan,
    plan = bench.PLANS["default"]
    s3 = [t for t in bench.tasks_for(plan, "cpu", "f64", ["sedov"]) if t["kind"] == "sedov3d"]
    assert s3 and all(t["n"] ** 3 >= 1e5 for t in s3)
    assert not [t for t in bench.tasks_for(plan, "cpu", "f32", ["sedov"]) + bench.tasks_for(
        plan, "vulkan", "f64", ["sedov"]) if t["kind"] == "sedov3d"]
    rec = dict(bench.run_sedov3d(8, "riemann", reps=2), backend="cpu", fp="f64")
    assert rec["n"] == 512 and rec["particle_steps_per_s"] == pytest.approx(rec["n"] / rec["step_s"])
    # and without PySPH's environment the peer column is one skipped record that says why
    from tisph.studies import pysph_peer
    monkeypatch.setattr(pysph_peer, "PEER_VENV", tmp_path / "no-venv")
    rows = pysph_peer.peer_rows(plan, ["noh", "sedov"], False, bench.PROBLEMS)
    assert len(rows) == 1 and rows[0]["kind"] == "skipped" and "no PySPH venv" in rows[0]["reason"]
    text = write_all(tmp_path, [noh, sedov, rec] + rows)
    assert "## Noh and Sedov against their exact solutions" in text and "## 3D Sedov step" in text


def test_a_backend_group_runs_in_workers_of_bounded_size(monkeypatch):
    # Given 95 tasks of one (backend, precision) (a Taichi process holds at most 512 field trees, ~5 a point)
    seen = []
    monkeypatch.setattr(bench, "_run_worker", lambda b, fp, tasks, plan, timeout, out: seen.append(len(tasks))
                        or [dict(kind="point", i=t["i"]) for t in tasks])
    rows = bench.run_group("cpu", "f64", [dict(kind="point", i=i) for i in range(95)], {}, 10.0)
    # Then they run in workers of at most TASKS_PER_WORKER tasks, every task once and in order
    assert seen == [40, 40, 15] and bench.TASKS_PER_WORKER == 40
    assert [r["i"] for r in rows] == list(range(95))


def test_a_failed_task_is_named_by_its_problem_and_size():
    # Given failure records as the bench's workers write them: a 2D point, and a 3D Sedov step whose task
    # holds particles per side (the classic run fails at step 1 there, docs/stability.md),
    point = dict(kind="point", problem="sedov", method="classic", n=576, failure="u < 0")
    step3d = dict(kind="sedov3d", method="classic", n=47, failure="u < 0")
    # Then the summary's line names the problem with its N, and the 3D task as n³, not as a 2D "step N=47"
    assert bench_problems.task_label(point) == "sedov N=576"
    assert bench_problems.task_label(step3d) == "3D sedov step N=47³"
