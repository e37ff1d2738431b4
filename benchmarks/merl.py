"""The ``merl`` plugin: render cost against ``roughconductor``, table memory and load time,
and the quantization error of a MERL table.

Without ``--file``, MERL tables are built from ``roughconductor`` (Beckmann
α 0.2, Cu) and ``roughplastic`` (Beckmann α 0.1), the preview materials, with
:func:`pbrmodels.measured.tabulate_bsdf`; with ``--file`` a real MERL
``.binary`` file is timed as well (its quantization error is unknown: there
is no analytic original). Prints, from one run:

* load: ``read_merl`` and ``mi.load_dict`` (read, fill, sampling fit,
  texture upload) best of 3, and the bytes of the plugin's Dr.Jit texture;
* quantization: Σ|f_merl − f| cos θi cos θo / Σ f cos θi cos θo at 200 000
  uniform direction pairs with θi, θo < 80° (and over the whole hemisphere),
  for ``nearest`` and ``linear``;
* render: the material preview (llvm_ad_rgb, ``--resolution``², ``--spp``)
  with ``merl`` against the BSDF it was tabulated from, best of
  ``--repeat`` renders, alternating them, after a warm-up render that
  compiles the kernels; the time ratio (target ≤ 1.5 against
  ``roughconductor``), mean ΔE2000 between the two images (same seed), and
  the RMSE ratio over the sphere's pixels at equal spp, each against its
  own ``--ref-spp`` render (near 1: sampling as good as the analytic BSDF's).

    .venv/bin/python benchmarks/merl.py [--file gold-metallic-paint.binary] [--resolution 256] [--spp 64]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np

import pbrmodels
import timing
from pbrmodels import measured
from pbrmodels.images import compare
from pbrmodels.scenes.builtin import PREVIEW_MATERIALS, material_preview

ANALYTIC = {"roughconductor": PREVIEW_MATERIALS["roughconductor"], "roughplastic": PREVIEW_MATERIALS["roughplastic"]}


def best_of(function, repeat=3):
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        out = function()
        best = min(best, time.perf_counter() - start)
    return best, out


def render(scene, spp, seed):
    return np.array(mi.render(scene, spp=spp, seed=seed))


def timed(scenes: dict, spp: int, repeat: int) -> dict:
    """Best-of-``repeat`` time and last image of each scene, alternating them."""
    images = {key: render(scene, spp, seed=0) for key, scene in scenes.items()}  # compile
    best = {key: math.inf for key in scenes}
    for r in range(repeat):
        for key, scene in scenes.items():
            start = time.perf_counter()
            images[key] = render(scene, spp, seed=r + 1)
            best[key] = min(best[key], time.perf_counter() - start)
    return {key: (best[key], images[key]) for key in scenes}


def sphere_pixels(resolution) -> np.ndarray:
    """(H, W) mask of the preview's sphere, from the ``shape_index`` AOV (shape i is i + 1, 0 = none)."""
    scene = mi.load_dict(material_preview({"type": "diffuse"}, resolution,
                                          integrator={"type": "aov", "aovs": "s:shape_index"}))
    index = [shape.id() for shape in scene.shapes()].index("sphere") + 1
    return np.array(mi.render(scene, spp=1))[..., 0] == index


def quantization(path: str, analytic: dict, count: int = 200_000) -> dict:
    rng = np.random.default_rng(0)
    wi, wo = (v / np.linalg.norm(v, axis=1, keepdims=True) for v in rng.standard_normal((2, count, 3)))
    wi[:, 2], wo[:, 2] = np.abs(wi[:, 2]), np.abs(wo[:, 2])
    si = dr.zeros(mi.SurfaceInteraction3f, count)
    si.wi = mi.Vector3f(wi.T.astype(np.float32))
    wo_ = mi.Vector3f(wo.T.astype(np.float32))

    def values(bsdf):
        return np.asarray(mi.load_dict(bsdf).eval(mi.BSDFContext(), si, wo_), np.float64).T * wi[:, 2:]

    want = values(analytic)
    inner = np.minimum(wi[:, 2], wo[:, 2]) > math.cos(math.radians(80.0))
    out = {}
    for interpolation in ("nearest", "linear"):
        got = values({"type": "merl", "filename": path, "interpolation": interpolation})
        for key, mask in (("80", inner), ("90", np.ones(count, bool))):
            out[interpolation, key] = float(np.abs(got - want)[mask].sum() / want[mask].sum())
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--file", help="a real MERL .binary file to time as well")
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--ref-spp", type=int, default=512)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    pbrmodels.set_variant("llvm_ad_rgb")
    folder = Path(tempfile.mkdtemp(prefix="merl-bench-"))

    files = {}
    for name, bsdf in ANALYTIC.items():
        start = time.perf_counter()
        data = measured.tabulate_bsdf(bsdf)
        tabulate = time.perf_counter() - start
        files[name] = str(measured.write_merl(folder / f"{name}.binary", data.f, data.valid))
        print(f"tabulate_bsdf({name}): {tabulate:.2f} s (first call compiles), {data.n_valid:,} valid bins")
    if args.file:
        files["file"] = args.file

    print("\nload")
    loads, quant, renders = {}, {}, {}
    for name, path in files.items():
        t_read, _ = best_of(lambda: measured.read_merl(path))
        t_load, bsdf = best_of(lambda: mi.load_dict({"type": "merl", "filename": path}))
        tensor = bsdf.m_table.tensor()  # the plugin's Dr.Jit texture
        nbytes = dr.width(tensor.array) * 4
        loads[name] = (t_read, t_load)
        print(f"  {name:>15}: read_merl {t_read:.3f} s, load_dict {t_load:.3f} s, "
              f"table {nbytes / 2**20:.1f} MiB float32 ({nbytes // 4:,} values), file {Path(path).stat().st_size / 2**20:.1f} MiB")

    print("\nquantization error Σ|Δf| cos cos / Σ f cos cos (θi, θo < 80°; whole hemisphere)")
    for name, analytic in ANALYTIC.items():
        q = quant[name] = quantization(files[name], analytic)
        print(f"  {name:>15}: nearest {q['nearest', '80']:.4f} ({q['nearest', '90']:.4f}), "
              f"linear {q['linear', '80']:.4f} ({q['linear', '90']:.4f})")

    res = (args.resolution, args.resolution)
    print(f"\nrender: material preview, llvm_ad_rgb, {res[0]}x{res[1]}, {args.spp} spp, best of {args.repeat}, "
          f"RMSE against {args.ref_spp} spp")
    print(f"  {'merl table of':>15} {'interp':>8} {'t merl':>7} {'t analytic':>10} {'ratio':>6} "
          f"{'ΔE2000':>7} {'rmse ratio':>10}")
    sphere = sphere_pixels(res)
    for name, analytic in ANALYTIC.items():
        for interpolation in ("nearest", "linear"):
            merl = {"type": "merl", "filename": files[name], "interpolation": interpolation}
            scenes = {"merl": mi.load_dict(material_preview(merl, res)),
                      "analytic": mi.load_dict(material_preview(analytic, res))}
            row = timed(scenes, args.spp, args.repeat)
            same_seed = [render(scenes[k], args.spp, seed=0) for k in ("merl", "analytic")]
            delta_e = float(compare.delta_E_2000(*same_seed).mean())
            rmse = {}
            for key in scenes:
                reference = render(scenes[key], args.ref_spp, seed=1000)
                rmse[key] = float(np.sqrt(np.mean((row[key][1] - reference)[sphere] ** 2)))
            renders[name, interpolation] = (row['merl'][0] / row['analytic'][0], delta_e, rmse['merl'] / rmse['analytic'])
            print(f"  {name:>15} {interpolation:>8} {row['merl'][0]:7.2f} {row['analytic'][0]:10.2f} "
                  f"{row['merl'][0] / row['analytic'][0]:6.2f} {delta_e:7.3f} {rmse['merl'] / rmse['analytic']:10.2f}")
    rows = [[f"`{name}` ({'α 0.2, Cu' if name == 'roughconductor' else 'α 0.1'})", f"{loads[name][1]:.2f} s",
             f"{quant[name]['nearest', '80']:.4f} ({quant[name]['nearest', '90']:.4f})",
             f"{quant[name]['linear', '80']:.4f} ({quant[name]['linear', '90']:.4f})",
             f"{renders[name, 'nearest'][0]:.2f}", f"{renders[name, 'linear'][0]:.2f}",
             f"{renders[name, 'nearest'][2]:.2f} / {renders[name, 'linear'][2]:.2f}",
             f"{renders[name, 'nearest'][1]:.2f} / {renders[name, 'linear'][1]:.2f}"] for name in ANALYTIC]
    timing.write_table(
        "merl", ["MERL table of", "load_dict", "quantization, nearest", "linear", "time merl / analytic, nearest",
                 "linear", "RMSE ratio nearest / linear", "mean ΔE2000 nearest / linear"], rows,
        command=" ".join(["python", "benchmarks/merl.py", *sys.argv[1:]]),
        note=f"Tables built with `tabulate_bsdf`. Quantization: Σ|f_merl − f| cos θi cos θo / Σ f cos θi cos θo at "
             f"200 000 uniform pairs with θi, θo < 80° (whole hemisphere in brackets). Render: material preview, "
             f"llvm_ad_rgb, {res[0]}×{res[1]}, {args.spp} spp, best of {args.repeat} alternating renders; RMSE over "
             f"the sphere against each one's own {args.ref_spp}-spp render; ΔE2000 between the merl and the analytic image "
             f"(same seed). `read_merl` of a table: "
             + ", ".join(f"{loads[n][0]:.2f} s" for n in ANALYTIC) + ".")
    if args.file:
        scenes = {"merl": mi.load_dict(material_preview({"type": "merl", "filename": args.file}, res)),
                  "roughconductor": mi.load_dict(material_preview(ANALYTIC["roughconductor"], res))}
        row = timed(scenes, args.spp, args.repeat)
        print(f"  {Path(args.file).name}: {row['merl'][0]:.2f} s vs roughconductor {row['roughconductor'][0]:.2f} s, "
              f"ratio {row['merl'][0] / row['roughconductor'][0]:.2f}")


if __name__ == "__main__":
    main()
