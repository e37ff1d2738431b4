"""Benchmark of the fitting pipeline: JAX/optimistix against SciPy.

The same residuals (Blinn-Phong against sampled Mitsuba references, Ngan
loss, kd and ks eliminated by bounded least squares per channel), the same
data and the same starting point are fitted

* with the pipeline's residual function and ``optimistix.LevenbergMarquardt``
  (jit, float64; a batch with ``jax.vmap``), and
* with ``scipy.optimize.least_squares(method="lm")`` (MINPACK) on the same
  residuals written in NumPy (its Jacobian by finite differences, as SciPy
  has no derivatives).

It prints the time per fit after compilation for one reference and for a
batch of 64 references, the ratios, the whole pipeline's time per fit
(grid search + two LM runs) and the time to sample a reference at 10⁶
direction pairs with ``bsdf.eval``. JAX (one reference) and SciPy are
timed the same way: on the same references, alternately, ``--repeats``
runs each, medians; the batches' times are medians of ``--repeats`` runs.

``--measured`` runs the measurement-scale case instead (:func:`measured_case`):
one MERL-size table, every model, JAX/optimistix against SciPy on the same
residual function, data and start, and the whole pipeline's time per fit.

It also prints two floors: the batched cost of one evaluation of these
residuals, and of one residual plus one Jacobian column (``jax.linearize``),
times the median LM step count. Every Levenberg–Marquardt step evaluates the
residuals at least once, so SciPy's time over the first floor bounds the
ratio any LM over this residual function, in float64, on the machine it runs
on, could reach (the second floor is what a step with a Jacobian costs at
the least). Run: ``python benchmarks/fit.py``.

``--sweep-parts`` times the parts of the default sweep
(``data/sweeps/default.json``) instead (:func:`sweep_parts`): tracing,
lowering and compiling each solver it needs, and each model's fits after
compilation.

``--save-data FILE.npz`` stores the direction set and the 64 sampled
references; ``--data FILE.npz`` fits those instead of sampling, with no
Mitsuba needed (the JAX side then runs on whatever device JAX picks, a GPU
included, and the sampling line is skipped). Where the package is not
installed, the script imports it from the checkout it lies in.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

BATCH = 64
START_N = 50.0


def import_from_checkout() -> None:
    """Make ``pbrmodels.fits`` importable when the package is not installed
    (a machine with JAX but no ``pip install``): ``pyproject.toml`` maps the
    checkout's ``fits/`` into the package, so add the checkout to the
    package's search path the same way."""
    try:
        import pbrmodels.fits  # noqa: F401
        return
    except ImportError:
        pass
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root))
    import pbrmodels

    pbrmodels.__path__.append(str(root))
    import pbrmodels.fits  # noqa: F401


def references(count: int) -> list[dict]:
    """``count`` Beckmann/GGX conductor and dielectric references."""
    materials = ("Ag", "Al", "Au", "Cr", "Cu", "W")
    alphas = np.geomspace(0.06, 0.45, 8)
    out = []
    for i in range(count):
        alpha = float(alphas[i % len(alphas)])
        dist = ("beckmann", "ggx")[(i // len(alphas)) % 2]
        if i % 7 == 6:
            out.append({"type": "roughdielectric", "distribution": dist, "alpha": alpha})
        else:
            out.append({"type": "roughconductor", "distribution": dist, "alpha": alpha,
                        "material": materials[i % len(materials)]})
    return out


# --------------------------------------------------------------------------
# The residuals in NumPy (a transcription of pbrmodels.reference.blinn_phong
# and pbrmodels.fits.solve.project for the Ngan loss)
# --------------------------------------------------------------------------

def numpy_nnls2(a11, a12, a22, b1, b2, upper=1.0):
    def q(x, y):
        return a11 * x * x + 2 * a12 * x * y + a22 * y * y - 2 * b1 * x - 2 * b2 * y

    det = a11 * a22 - a12 * a12
    safe = np.where(det > 0, det, 1.0)
    xu, yu = (a22 * b1 - a12 * b2) / safe, (a11 * b2 - a12 * b1) / safe
    interior = (det > 0) & (xu >= 0) & (yu >= 0) & (xu <= upper) & (yu <= upper)
    candidates = []
    for c in (0.0, upper):
        candidates.append((np.full_like(b1, c), np.clip((b2 - a12 * c) / a22, 0, upper)))
        candidates.append((np.clip((b1 - a12 * c) / a11, 0, upper), np.full_like(b2, c)))
    x, y = candidates[0]
    for cx, cy in candidates[1:]:
        better = q(cx, cy) < q(x, y)
        x, y = np.where(better, cx, x), np.where(better, cy, y)
    return np.where(interior, xu, x), np.where(interior, yu, y)


class NumpyResiduals:
    """Blinn-Phong Ngan residuals of one reference, y = [log n]."""

    def __init__(self, shared: dict, rho: np.ndarray):
        self.rho = rho
        self.c = shared["cos_o"][:, None]
        self.w = shared["fit_weight"][:, None]
        h = shared["wi"] + shared["wo"]
        self.nh = h[:, 2] / np.linalg.norm(h, axis=1)
        self.scale = np.sqrt(self.w / self.w.sum()) * self.c

    def __call__(self, y):
        n = np.exp(y[0])
        norm = (n + 2) * (n + 4) / (8 * np.pi * (2 ** (-n / 2) + n))
        lobe = (norm * np.where(self.nh > 0, self.nh, 0.0) ** n)[:, None]
        d = 1 / np.pi
        W = self.w * self.c * self.c
        a11 = d * d * W.sum(0)
        a12 = d * (W * lobe).sum(0)
        a22 = np.maximum((W * lobe * lobe).sum(0), 1e-300)
        b1 = d * (W * self.rho).sum(0)
        b2 = (W * lobe * self.rho).sum(0)
        kd, ks = numpy_nnls2(a11, a12, a22, b1, b2)
        f = kd * d + ks * lobe
        return (self.scale * (f - self.rho)).ravel()


def best_of(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times)


def sample_all(repeats: int):
    """Time sampling one reference at 10⁶ pairs, then sample the batch's
    references over the default direction set (llvm_ad_rgb, cached)."""
    import pbrmodels
    from pbrmodels.fits.directions import default_directions
    from pbrmodels.fits.reference import eval_bsdf, load_bsdf, sample_reference

    pbrmodels.set_variant("llvm_ad_rgb")
    rng = np.random.default_rng(0)
    v = rng.normal(size=(2, 1_000_000, 3))
    v[..., 2] = np.abs(v[..., 2])
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    bsdf = load_bsdf({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"})
    eval_bsdf(bsdf, v[0][:1000], v[1][:1000])
    t_sample, _ = best_of(lambda: eval_bsdf(bsdf, v[0], v[1]), repeats)
    print(f"sample a reference at 1e6 direction pairs (bsdf.eval, llvm_ad_rgb): {t_sample:.3f} s "
          f"(goal < 1 s)")

    d = default_directions()
    return d, np.stack([sample_reference(r, d) for r in references(BATCH)])


# --------------------------------------------------------------------------
# The measurement-scale case: one MERL-size table, every model
# --------------------------------------------------------------------------

#: Starting shape values of the measured case (near, not at, the optimum).
MEASURED_STARTS = {"phong": 20.0, "blinnphong": 50.0, "torrance_sparrow": 0.15}


def measured_case(repeats: int) -> None:
    """Every model fitted to one MERL-size table (90 × 90 × 180 bins × 3
    channels, tabulated from Beckmann α = 0.2 Cu; the bins with θi, θo < 80°
    enter the fit): JAX/optimistix against SciPy on the same residual
    function, data and start.

    SciPy's ``least_squares(method="lm")`` (MINPACK) calls the pipeline's
    own residual function, jitted, as a NumPy callable, with its default
    finite-difference Jacobian; JAX runs the pipeline's LM polish (the same
    residuals, unknowns scaled, optimistix LM), jitted. The two are timed
    alternately, ``repeats`` times each, medians printed; the whole
    pipeline (grid on every k-th pair, two starts, LM on every pair) is
    timed after compilation too.
    """
    import jax
    import jax.numpy as jnp
    import optimistix as optx
    from scipy.optimize import least_squares

    import pbrmodels
    from pbrmodels import measured
    from pbrmodels.fits.directions import measured_directions
    from pbrmodels.fits.models import FitModel
    from pbrmodels.fits.solve import MAX_STEPS, lm_solver, make_residuals, scaled, shared_data, solve, unknown_scales

    pbrmodels.set_variant("llvm_ad_rgb")
    table = measured.tabulate_bsdf({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2,
                                    "material": "Cu"})
    d = measured_directions(80.0)
    rho = table.f.reshape(-1, 3)[d.bins]
    print(f"measured case: a MERL-size table, {measured.MERL_BINS} bins × 3 channels; "
          f"{len(d)} bins with θi, θo < 80° enter the fit ({3 * len(d)} residuals)")
    for name, fresnel in (("lambert", None), ("phong", None), ("blinnphong", None), ("torrance_sparrow", "F0")):
        model = FitModel(name, fresnel)
        # -- the whole pipeline, after compilation
        solve(model, rho[None], [{}], d)
        t0 = time.perf_counter()
        (solution,) = solve(model, rho[None], [{}], d)
        t_pipeline = time.perf_counter() - t0
        shape = {k: round(float(v), 4) for k, v in solution.params.items() if k in ("n", "m")}
        if model.shape is None:
            print(f"  {name:17s}: pipeline {t_pipeline:6.2f} s per fit after compilation "
                  "(linear: no LM, kd by projection)")
            continue
        _, residuals = make_residuals(model, "ngan")
        with jax.enable_x64(True):
            shared = {k: jnp.asarray(v, dtype=jnp.float64) for k, v in shared_data(d).items()}
            args = ({"rho": jnp.asarray(rho), "fresnel": {}, "mask": jnp.ones(len(d))}, shared)
            y0 = model.initial(MEASURED_STARTS[name])
            flat0, unravel = jax.flatten_util.ravel_pytree(y0)

            def polish(y0):
                scale = unknown_scales(residuals, y0, args)
                sol = optx.least_squares(scaled(residuals, scale), lm_solver(),
                                         jax.tree.map(jnp.multiply, y0, scale), args=args,
                                         max_steps=MAX_STEPS, throw=False)
                return jax.tree.map(jnp.divide, sol.value, scale), sol.stats["num_steps"]

            jax_polish = jax.jit(polish)
            residual_np = jax.jit(lambda flat: residuals(unravel(flat), args))
            t0 = time.perf_counter()
            y_jax, steps = jax.block_until_ready(jax_polish(y0))
            t_compile = time.perf_counter() - t0
            residual_np(flat0).block_until_ready()

            def scipy_fit():
                return least_squares(lambda x: np.asarray(residual_np(jnp.asarray(x))), np.asarray(flat0),
                                     method="lm", xtol=1e-7, ftol=1e-10)

            t_jax, t_scipy = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                jax.block_until_ready(jax_polish(y0))
                t_jax.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                sol = scipy_fit()
                t_scipy.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            residual_np(flat0).block_until_ready()
            t_residual = time.perf_counter() - t0
        numpy_note = ""
        if name == "blinnphong":
            # SciPy as a SciPy user would run it: the residuals transcribed in NumPy
            fun = NumpyResiduals(shared_data(d), rho)
            t_numpy = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                sol_np = least_squares(fun, np.array([np.log(MEASURED_STARTS[name])]), method="lm",
                                       xtol=1e-7, ftol=1e-10)
                t_numpy.append(time.perf_counter() - t0)
            numpy_note = (f"; SciPy on the NumPy transcription {statistics.median(t_numpy):.2f} s "
                          f"(ratio {statistics.median(t_numpy) / statistics.median(t_jax):.2f} ×, "
                          f"n {float(np.exp(sol_np.x[0])):.5g})")
        shape_key = model.shape
        jax_value = float(np.exp(np.asarray(y_jax[f"log_{shape_key}"])))
        scipy_value = float(np.exp(unravel(jnp.asarray(sol.x))[f"log_{shape_key}"]))
        j, sp = statistics.median(t_jax), statistics.median(t_scipy)
        print(f"  {name:17s}: pipeline {t_pipeline:6.2f} s per fit after compilation ({shape}); "
              f"LM from {shape_key} = {MEASURED_STARTS[name]:g}: JAX/optimistix {j:6.2f} s "
              f"({int(steps)} steps; compile {t_compile:.0f} s), SciPy {sp:6.2f} s ({sol.nfev} residual "
              f"evaluations of {1e3 * t_residual:.0f} ms), ratio SciPy / JAX {sp / j:5.2f} ×; "
              f"{shape_key} {jax_value:.5g} vs {scipy_value:.5g} (medians of {repeats}, alternated){numpy_note}")


# --------------------------------------------------------------------------
# The parts of the default sweep: compile and fit, per solver
# --------------------------------------------------------------------------

def sweep_parts() -> None:
    """For every solver the default sweep compiles (one per model and
    Torrance–Sparrow Fresnel kind): the seconds spent tracing, lowering and
    compiling it (XLA) for the sweep's batch shapes, then the seconds per
    fit of its references after compilation, with the median LM steps.
    The references are sampled first (and cached): their time is not in
    the figures."""
    import json
    import warnings

    import jax
    import jax.numpy as jnp

    import pbrmodels
    from pbrmodels.datafiles import data_path
    from pbrmodels.fits.directions import sample_set
    from pbrmodels.fits.fitting import _fit_model, fresnel_data
    from pbrmodels.fits.reference import reference_fresnel, sample_reference
    from pbrmodels.fits.solve import CHUNK, MAX_STEPS, PAIR_BUCKET, _padded, batch_solver, shared_data, solve
    from pbrmodels.fits.sweep import expand_references

    pbrmodels.set_variant("llvm_ad_rgb")
    config = json.loads(data_path("sweeps", "default.json").read_text())
    references = expand_references(config["references"])
    d = sample_set("default", 80.0)
    rhos = [sample_reference(r, d) for r in references]
    pairs = -(-len(d) // PAIR_BUCKET) * PAIR_BUCKET
    groups = {}
    for model in config["models"]:
        for i, reference in enumerate(references):
            fresnel = reference_fresnel(reference) if model == "torrance_sparrow" else None
            fit_model, _ = _fit_model(model, fresnel.kind if fresnel else "none", None)
            groups.setdefault(fit_model, []).append((i, fresnel_data(fit_model, fresnel)))
    print(f"default sweep: {len(references)} references × {len(config['models'])} models, {len(d)} pairs "
          f"(padded to {pairs}), batches of {CHUNK}; {len(groups)} solvers")
    totals = {"trace": 0.0, "lower": 0.0, "compile": 0.0, "fit": 0.0}
    for fit_model, members in groups.items():
        with jax.enable_x64(True):
            solver = batch_solver(fit_model, "ngan", False, MAX_STEPS, 1)
            shared = {k: jnp.asarray(_padded(v, pairs, zero=k.endswith("weight")), dtype=jnp.float64)
                      for k, v in shared_data(d).items()}
            batch = {"rho": jnp.zeros((CHUNK, pairs, 3)), "mask": jnp.ones((CHUNK, pairs)),
                     "fresnel": jax.tree.map(lambda *xs: jnp.asarray(np.stack(xs[:1] * CHUNK)),
                                             *[data for _, data in members[:1]])}
            t0 = time.perf_counter()
            traced = solver.trace(batch, shared)
            t1 = time.perf_counter()
            lowered = traced.lower()
            t2 = time.perf_counter()
            lowered.compile()
            t3 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            args = (np.stack([rhos[i] for i, _ in members]), [data for _, data in members], d)
            solve(fit_model, *args)  # compiled (and run) once, as the sweep does
            t4 = time.perf_counter()
            solutions = solve(fit_model, *args)
            t5 = time.perf_counter()
        parts = {"trace": t1 - t0, "lower": t2 - t1, "compile": t3 - t2, "fit": t5 - t4}
        totals = {k: totals[k] + parts[k] for k in totals}
        steps = statistics.median(s.steps for s in solutions)
        label = fit_model.name + (f" ({fit_model.fresnel})" if fit_model.fresnel else "")
        print(f"  {label:31s}: trace {parts['trace']:4.1f} s, lower {parts['lower']:3.1f} s, XLA compile "
              f"{parts['compile']:4.1f} s; {len(members)} fits {parts['fit']:5.1f} s "
              f"({1e3 * parts['fit'] / len(members):.0f} ms per fit, median {steps:g} LM steps)")
    print(f"  all solvers: trace {totals['trace']:.1f} s + lower {totals['lower']:.1f} s + XLA compile "
          f"{totals['compile']:.1f} s = {totals['trace'] + totals['lower'] + totals['compile']:.1f} s to compile; "
          f"fits {totals['fit']:.1f} s after compilation")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scipy-fits", type=int, default=8, help="references fitted with SciPy (8)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--measured", action="store_true",
                        help="run the measurement-scale case only: one MERL-size table, every model")
    parser.add_argument("--sweep-parts", action="store_true",
                        help="time the default sweep's parts only: each solver's tracing, lowering and "
                             "compiling, and its fits after compilation")
    stored = parser.add_mutually_exclusive_group()
    stored.add_argument("--save-data", metavar="FILE.npz", help="store the directions and sampled references")
    stored.add_argument("--data", metavar="FILE.npz", help="fit stored samples (no Mitsuba, no sampling line)")
    args = parser.parse_args()

    import jax
    import jax.numpy as jnp
    import optimistix as optx
    from scipy.optimize import least_squares

    import_from_checkout()
    if args.sweep_parts:
        print(f"pbrmodels fit benchmark, the default sweep's parts — {jax.devices()[0].platform}, "
              f"{__import__('os').cpu_count()} CPU cores")
        sweep_parts()
        return
    if args.measured:
        import jax.flatten_util  # noqa: F401

        print(f"pbrmodels fit benchmark, measured case — {jax.devices()[0].platform}, "
              f"{__import__('os').cpu_count()} CPU cores")
        measured_case(args.repeats)
        return

    from pbrmodels.fits.directions import DirectionSet
    from pbrmodels.fits.models import FitModel
    from pbrmodels.fits.solve import (CHUNK, MAX_STEPS, lm_solver, make_residuals, scaled, shared_data, solve,
                                      unknown_scales)

    print(f"pbrmodels fit benchmark — {jax.devices()[0].platform} ({jax.device_count()} device), "
          f"{__import__('os').cpu_count()} CPU cores")
    if args.data:
        with np.load(args.data) as stored:
            d = DirectionSet(**{k: stored[k] for k in ("wi", "wo", "weight", "theta_i", "part")})
            rhos = stored["rhos"]
        print(f"references: {len(rhos)} stored in {args.data} (sampling not timed)")
    else:
        d, rhos = sample_all(args.repeats)
        if args.save_data:
            np.savez_compressed(args.save_data, rhos=rhos, wi=d.wi, wo=d.wo, weight=d.weight,
                                theta_i=d.theta_i, part=d.part)
    if len(rhos) != BATCH:
        raise SystemExit(f"expected {BATCH} references, got {len(rhos)}")

    shared_np = shared_data(d)
    model = FitModel("blinnphong")
    _, residuals = make_residuals(model, "ngan")
    solver = lm_solver()

    with jax.enable_x64(True):
        shared = {k: jnp.asarray(x, dtype=jnp.float64) for k, x in shared_np.items()}

        def problem(rho):
            """The residuals' data for one reference (Blinn-Phong needs no Fresnel data)."""
            return ({"rho": rho, "fresnel": {}}, shared)

        def one(y0, rho):
            # exactly the pipeline's polish: unknowns scaled by the Jacobian, then LM
            args = problem(rho)
            scale = unknown_scales(residuals, y0, args)
            sol = optx.least_squares(scaled(residuals, scale), solver, jax.tree.map(jnp.multiply, y0, scale),
                                     args=args, max_steps=MAX_STEPS, throw=False)
            return sol.value["log_n"] / scale["log_n"], sol.stats["num_steps"]

        single = jax.jit(one)
        batched = jax.jit(jax.vmap(one))
        # vmap in groups of 8, the groups one after another (lax.map)
        grouped = jax.jit(lambda y, r: jax.lax.map(lambda a: jax.vmap(one)(*a), (
            jax.tree.map(lambda v: v.reshape(8, -1), y), r.reshape(8, -1, *r.shape[1:]))))
        y0 = {"log_n": jnp.log(jnp.asarray(START_N))}
        y0s = {"log_n": jnp.full(BATCH, np.log(START_N))}
        rho_j = jnp.asarray(rhos)
        # compile (timed once), then time
        t0 = time.perf_counter()
        jax.block_until_ready(single(y0, rho_j[0]))
        t_compile_single = time.perf_counter() - t0
        t0 = time.perf_counter()
        n_batch, steps_batch = (np.asarray(x) for x in jax.block_until_ready(batched(y0s, rho_j)))
        t_compile_batch = time.perf_counter() - t0
        jax.block_until_ready(grouped(y0s, rho_j))
        _, t_batch = best_of(lambda: jax.block_until_ready(batched(y0s, rho_j)), args.repeats)
        _, t_grouped = best_of(lambda: jax.block_until_ready(grouped(y0s, rho_j)), args.repeats)

        # the floor: one residual + one Jacobian column per step, batched
        def residual_and_column(log_n, rho):
            value, column = jax.linearize(
                lambda x: residuals({"log_n": x}, problem(rho)), log_n)
            return value, column(jnp.ones_like(log_n))

        floor_eval = jax.jit(jax.vmap(residual_and_column))
        floor_residual = jax.jit(jax.vmap(lambda y, rho: residuals(y, problem(rho))))
        jax.block_until_ready(floor_eval(y0s["log_n"], rho_j))
        jax.block_until_ready(floor_residual(y0s, rho_j))
        t_eval, _ = best_of(lambda: jax.block_until_ready(floor_eval(y0s["log_n"], rho_j)), 2 * args.repeats)
        t_res, _ = best_of(lambda: jax.block_until_ready(floor_residual(y0s, rho_j)), 2 * args.repeats)

    # -- SciPy on the same residuals, alternated with JAX on the same references -------
    # Both sides are timed the same way: each of the first --scipy-fits
    # references is fitted by JAX (one reference, jitted) and by SciPy one
    # after the other, --repeats times; each side's figure is the median of
    # its runs. Alternating keeps a change of the shared machine's load from
    # favouring one side.
    jax_times, scipy_times, scipy_n = [], [], []
    for b in range(args.scipy_fits):
        fun = NumpyResiduals(shared_np, rhos[b])
        with jax.enable_x64(True):  # the JAX side runs in float64, as compiled above
            r_jax = np.asarray(residuals(y0, problem(rho_j[b])))
            np.testing.assert_allclose(fun(np.array([np.log(START_N)])), r_jax, rtol=1e-9, atol=1e-12)
            jax.block_until_ready(single(y0, rho_j[b]))
            for _ in range(args.repeats):
                start = time.perf_counter()
                jax.block_until_ready(single(y0, rho_j[b]))
                jax_times.append(time.perf_counter() - start)
                start = time.perf_counter()
                sol = least_squares(fun, np.array([np.log(START_N)]), method="lm", xtol=1e-7, ftol=1e-10)
                scipy_times.append(time.perf_counter() - start)
        scipy_n.append(float(np.exp(sol.x[0])))
    t_scipy = statistics.median(scipy_times)
    t_single = statistics.median(jax_times)
    fun = NumpyResiduals(shared_np, rhos[0])
    t_numpy_eval, _ = best_of(lambda: fun(np.array([np.log(START_N)])), 20)
    agree = np.max(np.abs(np.array(scipy_n) / np.exp(np.asarray(n_batch[:args.scipy_fits])) - 1))

    # -- the whole pipeline (grid search + 2 LM runs per reference) -------------------
    solve(model, rhos[:CHUNK], [{}] * CHUNK, d)  # compile
    t_pipe, _ = best_of(lambda: solve(model, rhos, [{}] * BATCH, d), 1)

    print(f"blinnphong, Ngan loss, {len(d)} direction pairs × 3 channels, start n = {START_N:g}")
    print(f"  compile: single {t_compile_single:.1f} s, batch of {BATCH} {t_compile_batch:.1f} s")
    print(f"  JAX/optimistix, one reference       : {1e3 * t_single:8.1f} ms per fit "
          f"(median of {len(jax_times)}: {args.scipy_fits} references × {args.repeats}, alternated with SciPy)")
    print(f"  JAX/optimistix, batch of {BATCH} (vmap)  : {1e3 * t_batch / BATCH:8.1f} ms per fit "
          f"({1e3 * t_batch:.0f} ms per batch; LM steps median {int(np.median(steps_batch))}, "
          f"max {int(np.max(steps_batch))}: a vmapped loop runs to the slowest)")
    print(f"  JAX/optimistix, 64 as 8 × vmap of 8  : {1e3 * t_grouped / BATCH:8.1f} ms per fit")
    print(f"  SciPy least_squares (lm), NumPy     : {1e3 * t_scipy:8.1f} ms per fit "
          f"(median of {len(scipy_times)}, the same references and runs; n agrees to {agree:.1e})")
    print(f"  ratio SciPy / JAX, one reference    : {t_scipy / t_single:8.1f} ×")
    print(f"  ratio SciPy / JAX, batch of {BATCH}      : {t_scipy / (t_batch / BATCH):8.1f} ×  (target ≥ 10 ×)")
    print(f"  ratio SciPy / JAX, 8 × vmap of 8     : {t_scipy / (t_grouped / BATCH):8.1f} ×")
    steps_median = float(np.median(steps_batch))
    floor_res, floor_jac = (t / BATCH * steps_median for t in (t_res, t_eval))
    print(f"  floors, per fit in the batch × {steps_median:g} median LM steps "
          f"(one NumPy residual evaluation: {1e3 * t_numpy_eval:.3f} ms):")
    print(f"    one residual evaluation per step  : {1e3 * t_res / BATCH:.3f} ms/step → {1e3 * floor_res:5.1f} ms "
          f"per fit; SciPy / floor {t_scipy / floor_res:5.1f} ×")
    print(f"    residual + Jacobian column        : {1e3 * t_eval / BATCH:.3f} ms/step → {1e3 * floor_jac:5.1f} ms "
          f"per fit; SciPy / floor {t_scipy / floor_jac:5.1f} ×")
    print(f"  full pipeline (48-point grid + 2 LM runs), batch of {BATCH}: "
          f"{1e3 * t_pipe / BATCH:.1f} ms per fit")


if __name__ == "__main__":
    main()
