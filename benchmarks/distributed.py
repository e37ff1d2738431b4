"""Distributed renders against in-process ones, on the same pass plan.

    .venv/bin/python benchmarks/distributed.py [--passes 16] [--pass-spp 8] [--resolution 160 120]
                                               [--repeat 3] [--estimate]

Prints, measured side by side in one run (Cornell box, path tracing, the
same plan of passes and seeds everywhere; every distributed image is checked
equal to the in-process one pixel for pixel), as medians of alternating
rounds (the load of a shared machine drifts):

* in-process (one process, Dr.Jit on every core) against one local Dask
  worker (the same cores): the ratio of wall times, target at most 1.15;
* two workers × cores/2 Dr.Jit threads (at least two: one deadlocks on EXR
  files) against one process on every core;
* the per-pass time, the per-task overhead of Dask (no-op tasks through
  :meth:`pbrmodels.rendering.distributed.DaskExecutor.map`, and render time minus
  in-process time per pass), and the clusters' start-up time.

Cluster start-up and each worker's first pass (scene load, kernel
compilation) are warm-up, outside the timed runs. ``--estimate`` then probes
every render of the final-quality report with 8 passes of 1 spp on this
machine and prints the report's estimated time on 1, 8 and 64 such machines.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

# This file's folder first on sys.path would make `import distributed` import this file, not Dask's package.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))
# timing.py lives in this folder: imported with the folder on the path for that one import only (Dask's
# spawned workers run this module's top level again, with the parent's path).
sys.path.insert(0, str(_HERE))
import timing  # noqa: E402
sys.path.remove(str(_HERE))


def timed_render(scene, parameters, plan, executor=None, threads=None):
    import drjit as dr

    from pbrmodels.rendering.render import render_converged

    if threads is not None:
        dr.set_thread_count(threads)
    start = time.perf_counter()
    result = render_converged(scene, parameters=parameters, integrator={"type": "path", "max_depth": -1},
                              spp=plan["passes"] * plan["pass_spp"], pass_spp=plan["pass_spp"], seed=1,
                              executor=executor)
    return time.perf_counter() - start, result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=16)
    parser.add_argument("--pass-spp", type=int, default=8)
    parser.add_argument("--resolution", type=int, nargs=2, default=(160, 120))
    parser.add_argument("--repeat", type=int, default=3, help="alternating timed rounds (medians reported)")
    parser.add_argument("--noop-tasks", type=int, default=200)
    parser.add_argument("--estimate", action="store_true", help="estimate the final report on 1, 8, 64 machines")
    parser.add_argument("--errors-from", metavar="REPORT.json",
                        help="with --estimate: a preview report's report.json, whose measured errors also "
                             "predict the spp each target needs")
    parser.add_argument("--estimate-only", action="store_true",
                        help="skip the timing rounds (overhead 0.1 s per task and 8 s start-up assumed)")
    args = parser.parse_args(argv)

    import drjit as dr

    import pbrmodels
    from pbrmodels.rendering.distributed import DaskExecutor, drjit_threads
    from pbrmodels.scenes.library import DATA_SCENES

    pbrmodels.set_variant("llvm_ad_rgb")
    if args.estimate_only:
        estimate(0.1, 8.0, preview_report=args.errors_from, argv=argv)
        return 0
    cores = dr.thread_count()
    scene = DATA_SCENES / "cornell_box.xml"
    parameters = {"resx": args.resolution[0], "resy": args.resolution[1]}
    plan = {"passes": args.passes, "pass_spp": args.pass_spp}
    print(f"plan: {args.passes} passes × {args.pass_spp} spp, {args.resolution[0]}×{args.resolution[1]}, "
          f"Cornell box path tracing; {cores} cores; medians of {args.repeat} alternating rounds")

    timed_render(scene, parameters, {"passes": 1, "pass_spp": 1}, threads=cores)  # warm-up: kernels compiled
    reference = timed_render(scene, parameters, plan, threads=cores)[1]

    # Both clusters up and warm (every worker has loaded the scene and compiled its kernels), then the
    # three configurations alternate, round after round: on a shared machine the load drifts.
    clusters, startup = {}, {}
    try:
        for workers, threads in ((1, cores), (2, drjit_threads(cores // 2))):
            start = time.perf_counter()
            clusters[workers] = DaskExecutor.local(workers, threads=threads)
            startup[workers] = time.perf_counter() - start
            timed_render(scene, parameters, {"passes": 2 * workers, "pass_spp": 1}, executor=clusters[workers])
        times = {"here": [], 1: [], 2: []}
        for _ in range(args.repeat):
            times["here"].append(timed_render(scene, parameters, plan, threads=cores)[0])
            for workers, ex in clusters.items():
                t, r = timed_render(scene, parameters, plan, executor=ex)
                assert np.array_equal(r.image, reference.image) and np.array_equal(r.stderr, reference.stderr)
                times[workers].append(t)
        t0 = time.perf_counter()
        list(clusters[1].map(abs, range(args.noop_tasks)))
        noop = (time.perf_counter() - t0) / args.noop_tasks
    finally:
        for ex in clusters.values():
            ex.close()

    t_here, t_one, t_two = (statistics.median(times[k]) for k in ("here", 1, 2))
    per_pass = t_here / args.passes
    overhead = (t_one - t_here) / args.passes
    print(f"medians of {args.repeat} alternating rounds (all runs: " + "; ".join(
        f"{k if k == 'here' else str(k) + ' worker'}: " + " ".join(f"{t:.2f}" for t in v) for k, v in times.items()) + ")")
    print(f"in-process, 1 process × {cores} Dr.Jit threads: {t_here:7.2f} s  ({per_pass * 1e3:.0f} ms per pass)")
    print(f"1 local Dask worker × {cores} Dr.Jit threads:  {t_one:7.2f} s  ratio {t_one / t_here:.3f} (target ≤ 1.15)")
    print(f"2 Dask workers × {drjit_threads(cores // 2)} Dr.Jit threads:       {t_two:7.2f} s  ratio {t_two / t_here:.3f} "
          f"against 1 process × {cores} threads")
    print(f"per-task overhead: no-op task {noop * 1e3:.1f} ms (one at a time, in order); a render pass on "
          f"1 worker − in-process {overhead * 1e3:+.1f} ms per pass")
    print(f"cluster start-up: 1 worker {startup[1]:.1f} s, 2 workers {startup[2]:.1f} s (plus each worker's "
          "first pass: scene load and kernel compilation, in the warm-up)")
    print("every distributed image equals the in-process one pixel for pixel")
    timing.write_table(
        "distributed", ["", "figure"],
        [[f"in-process, 1 process × {cores} Dr.Jit threads, per pass", f"{per_pass * 1e3:.0f} ms"],
         ["1 local worker / in-process (target ≤ 1.15)", f"{t_one / t_here:.3f}"],
         [f"2 workers × 1 thread / 1 process × {cores} threads", f"{t_two / t_here:.3f}"],
         ["per-task overhead: no-op task", f"{noop * 1e3:.1f} ms"],
         ["per-task overhead: pass on 1 worker − in-process", f"{overhead * 1e3:+.1f} ms"],
         ["cluster start-up, 1 worker / 2 workers", f"{startup[1]:.1f} s / {startup[2]:.1f} s"]],
        command=" ".join(["python", "benchmarks/distributed.py", *(argv if argv is not None else sys.argv[1:])]),
        note=f"Cornell box, path tracing, {args.passes} passes × {args.pass_spp} spp at "
             f"{args.resolution[0]}×{args.resolution[1]}, medians of {args.repeat} alternating rounds; every "
             "distributed image equal to the in-process one pixel for pixel.")
    if args.estimate:
        estimate(max(noop, overhead, 0.0), startup[1], preview_report=args.errors_from, argv=argv)
    return 0


def estimate(overhead: float, startup: float, probe: int = 8, preview_report: str | None = None,
             argv=None) -> None:
    """Probe every final-quality render here with ``probe`` passes of 1 spp: the time per spp and
    the error E after ``probe`` spp give the spp that reaches the render's target (E ∝ 1/√spp),
    at most its cap; the report's time on M machines follows from its passes and their times.

    ``preview_report`` (a preview-quality ``report.json``): each render's error measured there
    at its preview spp predicts the spp too; the larger prediction is used (a probe of 8 spp
    has rarely drawn the fireflies that dominate E later)."""
    import json

    import pbrmodels
    from pbrmodels.rendering.convergence import DEFAULT_PASSES, MIN_PASSES, TARGET_PASSES, pass_spp_for
    from pbrmodels.rendering.render import render_converged
    from pbrmodels.report import PREVIEW_SETTINGS
    from pbrmodels.scenes.library import discover
    from pbrmodels.scenes.builtin import PREVIEW_MATERIALS, material_preview

    measured = {}
    if preview_report:
        for r in json.loads(Path(preview_report).read_text())["renders"]:
            if r["metadata"].get("error"):
                measured[f"{r['manifest']}/{r['label']}"] = (r["metadata"]["spp"], r["metadata"]["error"])
    rows = []
    for manifest in discover().values():
        pbrmodels.set_variant(manifest.variant)
        for render in manifest.renders:
            kw = {"parameters": manifest.parameters_for(render, "final"), "integrator": render.integrator,
                  "pass_spp": 1}
            cap, target = manifest.spp_for(render, "final"), manifest.target_error_for(render, "final")
            render_converged(render.scene, spp=1, **kw)  # warm-up: scene loaded, kernels compiled
            r = render_converged(render.scene, spp=probe, **kw)
            per_spp = r.metadata["seconds"] / probe
            w, h = r.metadata["resolution"]
            pass_spp = pass_spp_for(cap, w * h, passes=TARGET_PASSES if target else DEFAULT_PASSES)
            name = f"{manifest.name}/{render.label}"
            needed = probe * (r.metadata["error"] / target) ** 2 if target else cap
            if target and name in measured:
                needed = max(needed, measured[name][0] * (measured[name][1] / target) ** 2)
            spp = cap if not target else min(cap, max(MIN_PASSES * pass_spp, math.ceil(needed)))
            rows.append((name, math.ceil(spp / pass_spp), pass_spp * per_spp, spp, cap, target))
    pbrmodels.set_variant("llvm_ad_rgb")
    settings = PREVIEW_SETTINGS["final"]
    for name, bsdf in PREVIEW_MATERIALS.items():  # fixed spp, their passes on the cluster too
        scene = material_preview(bsdf, settings["resolution"])
        render_converged(scene, spp=1, pass_spp=1)
        per_spp = render_converged(scene, spp=probe, pass_spp=1).metadata["seconds"] / probe
        pass_spp = pass_spp_for(settings["spp"], settings["resolution"][0] * settings["resolution"][1])
        rows.append((f"preview/{name}", math.ceil(settings["spp"] / pass_spp), pass_spp * per_spp,
                     settings["spp"], settings["spp"], None))

    print(f"\nfinal-quality report, estimated from {probe}-spp probes of every render on this machine "
          "(spp to reach the target from E ∝ 1/√spp, at most the cap"
          + (f"; errors measured in {preview_report} where larger" if preview_report else "") + "):")
    for name, passes, t_pass, spp, cap, target in rows:
        print(f"  {name:38s} {spp:5d} of {cap:5d} spp: {passes:4d} passes × {t_pass:7.2f} s"
              + (f"  target {target:g}" if target else ""))
    print("  (default fits not included)")
    totals = []
    for machines in (1, 8, 64):
        # One render after another; each render's passes spread over the machines' workers.
        total = sum(math.ceil(passes / machines) * (t_pass + (overhead if machines > 1 else 0.0))
                    for _, passes, t_pass, *_ in rows)
        total += startup if machines > 1 else 0.0
        print(f"  on {machines:2d} machine{'s' if machines > 1 else ' '} like this one: ~{total / 60:6.1f} min")
        totals.append([str(machines), f"{total / 60:.1f} min"])
    timing.write_table(
        "distributed_estimate", ["machines like this one", "estimated final-quality report"], totals,
        command=" ".join(["python", "benchmarks/distributed.py", *(argv if argv is not None else sys.argv[1:])]),
        note=f"Every render of the final-quality report probed with {probe} passes of 1 spp on this machine; the spp "
             "that reaches each target from E ∝ 1/√spp (or from the errors of `--errors-from`, where larger), at most "
             f"its cap; one render after another, each render's passes spread over the machines; {overhead:.3f} s "
             f"overhead per task and {startup:.1f} s start-up; the default fits left out.")


if __name__ == "__main__":
    sys.exit(main())
