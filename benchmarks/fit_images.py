"""Image-space check of the fits (the README's fitting section): ΔE2000 of
each fitted model against its reference in the material-preview scene.

Fits every model (``pbrmodels.fits.fit``, default options: Ngan's loss,
θ ≤ 80°) to Mitsuba's ``roughconductor`` (Beckmann, α 0.2, Cu), then runs
:func:`pbrmodels.fits.verify.verify` (the material preview at 256×192,
64 spp, both renders with the same seed, clipped to [0, 1], CIEDE2000) for
each ``--seeds`` value. The noise floor is the same comparison between two
renders of the reference with seeds s and s + 1000. Printed: mean and
95th-percentile ΔE2000 per model and seed, and their range over the seeds.

    .venv/bin/python benchmarks/fit_images.py [--seeds 0 1] [--spp 64]

About 5 minutes on 2 cores at load 12, about 1 minute of CPU (the fits take seconds; the renders the rest).
"""

from __future__ import annotations

import argparse
import tempfile
import warnings

import timing

REFERENCE = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"}
MODELS = ("torrance_sparrow", "phong", "blinnphong", "lambert")


def noise_floor(spp: int, seed: int, resolution) -> tuple[float, float]:
    """Mean and 95th-percentile ΔE2000 between two renders of the reference (seeds ``seed``, ``seed`` + 1000)."""
    import numpy as np

    from pbrmodels.images.compare import delta_E_2000
    from pbrmodels.rendering.render import render_scene
    from pbrmodels.scenes.builtin import material_preview

    images = [render_scene(material_preview(REFERENCE, resolution), spp=spp, seed=s, variant="llvm_ad_rgb")[0]
              for s in (seed, seed + 1000)]
    de = delta_E_2000(*(np.clip(i[..., :3], 0.0, 1.0) for i in images))
    return float(np.mean(de)), float(np.percentile(de, 95))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--spp", type=int, default=64)
    args = parser.parse_args()

    from pbrmodels.fits.fitting import FitWarning, fit
    from pbrmodels.fits.verify import RESOLUTION, verify

    print(f"{REFERENCE}; material preview {RESOLUTION[0]}x{RESOLUTION[1]}, {args.spp} spp, seeds {args.seeds}; "
          f"{timing.load()}")
    fitted = {}
    for model in MODELS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FitWarning)
            result = fit(model, REFERENCE)
        fitted[model] = result["bsdf"]
        print(f"  {model}: {result['params']} (converged {result['converged']})")
    rows = {model: [] for model in MODELS}
    rows["noise floor"] = []
    with tempfile.TemporaryDirectory() as folder:
        for seed in args.seeds:
            for model in MODELS:
                v = verify(REFERENCE, fitted[model], folder, spp=args.spp, seed=seed)
                rows[model].append((v["delta_e_mean"], v["delta_e_p95"]))
            rows["noise floor"].append(noise_floor(args.spp, seed, RESOLUTION))
    print(f"\n{'ΔE2000 vs reference':<20} " + " ".join(f"{'seed ' + str(s):>13}" for s in args.seeds)
          + f" {'range mean':>12} {'range p95':>12}")
    for name, values in rows.items():
        means, p95s = [v[0] for v in values], [v[1] for v in values]
        print(f"{name:<20} " + " ".join(f"{m:6.2f} /{p:5.1f}" for m, p in values)
              + f" {min(means):5.2f}–{max(means):<5.2f} {min(p95s):5.1f}–{max(p95s):<5.1f}")


if __name__ == "__main__":
    main()
