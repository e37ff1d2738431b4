"""Bias or noise? Each integrator of the matrix against its reference, in tile means over many seeds.

The integrator matrix (``tests/integrator_matrix.py``) decides a cell from
one look at a few spp, and looks again when it fails. This script measures
what a look cannot: for every tile of the matrix's materials scene (each BSDF
of ours plain and in each of Mitsuba's wrappers) and for Mitsuba's own
``diffuse`` and ``roughplastic`` in the same wrappers, the tile's mean
radiance under each integrator over ``--seeds`` renders, and

    z = (mean − reference mean) / √(SE² + SE_reference²)

for the pairs the matrix compares (volpath, volpathmis against path; direct
against volpath at max_depth 2; ptracer and attenuated_ptracer against path).
With about 70 tiles per pair, |z| up to about 3 is what chance gives (more
with the heavy tails of glossy tiles, whose standard error a few dozen seeds
underestimate); a tile of ours beyond it is looked at again over as many
other seeds. A tile of ours beyond it twice while Mitsuba's BSDFs in the same
wrapper stay within it would be a bug of ours.

Writes ``docs/benchmarks/integrator-bias.md``:

    .venv/bin/python benchmarks/integrator_bias.py [--spp 128] [--seeds 16]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import timing

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

#: (integrator, its reference), as the matrix pairs them
PAIRS = (("volpath", "path"), ("volpathmis", "path"), ("direct", "volpath2"), ("ptracer", "path"),
         ("attenuated_ptracer", "path"))
#: |z| beyond which a tile is listed
SHOWN = 3.0


def mitsuba_tiles(matrix) -> list[dict]:
    """Mitsuba's diffuse and roughplastic, plain and in each wrapper, as matrix tiles."""
    checker = matrix.checkerboard([0.5] * 3, [0.25] * 3)
    leaves = {"mitsuba diffuse": {"type": "diffuse", "reflectance": checker},
              "mitsuba roughplastic": {"type": "roughplastic", "alpha": 0.2, "diffuse_reflectance": checker}}
    return [{"plugin": name, "wrapper": wrapper or "", "shape": "back face" if wrapper == "twosided" else "sphere",
             "bsdf": matrix.wrapped(wrapper, leaf), "refused": None, "bug": None}
            for name, leaf in leaves.items() for wrapper in (None, *matrix.WRAPPERS)]


def tile_means(matrix, scene, tiles, integrator: str, spp: int, seeds: int, first_seed: int) -> np.ndarray:
    """(seeds, tiles): each tile's mean radiance in each render."""
    import mitsuba as mi

    loaded = mi.load_dict(matrix.spec(integrator))
    blocks = matrix.tile_blocks(tiles)
    out = []
    for seed in range(first_seed, first_seed + seeds):
        image = matrix.render(scene, loaded, seed, spp)[..., :3]
        out.append([image[rows, columns].mean() for rows, columns in blocks])
    return np.array(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=128)
    parser.add_argument("--seeds", type=int, default=16)
    args = parser.parse_args(argv)

    import mitsuba as mi

    import pbrmodels

    pbrmodels.set_variant("llvm_ad_rgb")
    import integrator_matrix as matrix

    folder = ROOT / "build" / "integrator-bias"
    folder.mkdir(parents=True, exist_ok=True)
    tiles = [t for t in matrix.material_tiles(folder) if not (t["refused"] or t["bug"])] + mitsuba_tiles(matrix)
    scene = mi.load_dict(matrix.materials_scene(tiles))
    print(f"{len(tiles)} tiles, {args.seeds} seeds × {args.spp} spp, {timing.load()}", flush=True)
    def rendered(first_seed: int, names) -> dict:
        out = {}
        for name in names:
            out[name] = tile_means(matrix, scene, tiles, name, args.spp, args.seeds, first_seed)
            print(f"  {name} rendered (seeds from {first_seed})", flush=True)
        return out

    def z_of(means, mine, reference):
        a, b = means[mine], means[reference]
        se = np.sqrt(a.var(axis=0, ddof=1) / len(a) + b.var(axis=0, ddof=1) / len(b))
        return (a.mean(axis=0) - b.mean(axis=0)) / se, a.mean(axis=0) / b.mean(axis=0)

    means = rendered(1000, dict.fromkeys(n for pair in PAIRS for n in pair))
    listed = {}
    for mine, reference in PAIRS:
        z, ratio = z_of(means, mine, reference)
        listed[mine, reference] = [k for k in np.argsort(-np.abs(z)) if abs(z[k]) >= SHOWN
                                   or (tiles[k]["plugin"].startswith("mitsuba ")
                                       and tiles[k]["wrapper"] in ("normalmap", "bumpmap"))]
    # a second look with independent seeds at the pairs where a tile of ours reached |z| ≥ SHOWN
    again_pairs = [pair for pair, ks in listed.items()
                   if any(not tiles[k]["plugin"].startswith("mitsuba ") for k in ks)]
    again = rendered(1000 + args.seeds, dict.fromkeys(n for pair in again_pairs for n in pair))

    rows, summary = [], []
    ours = [k for k, t in enumerate(tiles) if not t["plugin"].startswith("mitsuba ")]
    for mine, reference in PAIRS:
        z, ratio = z_of(means, mine, reference)
        z2 = z_of(again, mine, reference)[0] if (mine, reference) in again_pairs else None
        summary.append(f"{mine} against {reference}: largest |z| {np.max(np.abs(z[ours])):.2f} over {len(ours)} "
                       f"tiles of ours")
        print(summary[-1])
        for k in listed[mine, reference]:
            t = tiles[k]
            second = f"{z2[k]:+.2f}" if z2 is not None else "—"
            rows.append([f"{mine} / {reference}", t["plugin"], t["wrapper"] or "plain", f"{ratio[k]:.4f}",
                         f"{z[k]:+.2f}", second])
            print(f"  {t['plugin']:22s} {t['wrapper'] or 'plain':10s} ratio {ratio[k]:.4f} z {z[k]:+.2f} "
                  f"again {second}")
    note = ("Listed: every tile with |z| ≥ 3, and Mitsuba's own BSDFs in normalmap and bumpmap whatever their z; "
            f"*z again*: the same tile over {args.seeds} other seeds, where a tile of ours was listed. "
            + "; ".join(summary) + ".")
    path = timing.write_table("integrator-bias", ["integrator / reference", "BSDF", "wrapper", "mean ratio", "z",
                                                  "z again"],
                              rows, command=f"python benchmarks/integrator_bias.py --spp {args.spp} --seeds {args.seeds}",
                              note=note)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
