"""Which image loss makes image-space fits closest to the reference, as
reported: ΔE2000 (mean and p95) against the converged reference render.

The grid: ``roughconductor`` Cu, Au, Al × Beckmann, GGX × α 0.1, 0.3, 0.5,
each fitted by Blinn-Phong and Torrance–Sparrow (BRDF-space fit with the
defaults, then :func:`pbrmodels.fits.image_space.fit_image_space` from it
with each loss, every other setting equal). Each (reference, model, loss)
row is appended to ``--rows`` (JSON lines) as soon as it is done, and a run
skips the rows already there, so an interrupted run resumes; ``--table``
writes the tables from the rows so far (``docs/benchmarks/image_losses.md``,
per loss over the references every loss given has finished, and
``docs/benchmarks/image_losses_rows.md``, per row). Every loss but ``l2``
runs over the whole grid before ``l2`` does, and the references are
interleaved (materials, distributions and roughnesses alternate), so a
partial table compares the others on a spread of the grid.

    nice python benchmarks/image_losses.py --rows rows.jsonl [--resolution 64 48] [--steps 30]
        [--eval-spp 512] [--reference-error 0.02] [--losses lab lab_linear relmse l2] [--shard K N]
        [--table] [--name NAME]

``--shard K N`` runs every N-th reference from the K-th (so N
processes share the grid, each with its own ``--rows`` file); ``--table``
reads every ``--rows`` file given.

The image-space figures are those of the best validated iterate (the
``image_space`` evaluation), whether or not it beat the start beyond the
noise floor (``beats`` counts where it did); the converged references and
noise floors are cached (:mod:`pbrmodels.fits.image_space`).
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
import warnings
from pathlib import Path

import timing

MATERIALS = ("Cu", "Au", "Al")
DISTRIBUTIONS = ("beckmann", "ggx")
ALPHAS = (0.1, 0.3, 0.5)
MODELS = ("blinnphong", "torrance_sparrow")


def grid() -> list[tuple[dict, str]]:
    """(reference, model) pairs, interleaved so that any prefix spreads over the grid."""
    cells = list(itertools.product(MATERIALS, DISTRIBUTIONS, ALPHAS))
    order = sorted(range(len(cells)), key=lambda i: ((i * 7) % len(cells)))  # 7 is coprime with 18
    pairs = []
    for i in order:
        material, distribution, alpha = cells[i]
        reference = {"type": "roughconductor", "distribution": distribution, "alpha": alpha, "material": material}
        pairs += [(reference, model) for model in MODELS]
    return pairs


def row_key(reference: dict, model: str, loss: str) -> str:
    return json.dumps([reference, model, loss], sort_keys=True)


def read_rows(path: Path) -> dict:
    rows = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                rows[row_key(row["reference"], row["model"], row["loss"])] = row
    return rows


def run_row(reference, model, loss, args, brdf_cache) -> dict:
    from pbrmodels.fits import fit
    from pbrmodels.fits.fitting import FitWarning
    from pbrmodels.fits.image_space import fit_image_space

    key = json.dumps([reference, model], sort_keys=True)
    if key not in brdf_cache:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FitWarning)
            brdf_cache[key] = fit(model, reference)["params"]
    begin = time.perf_counter()
    result = fit_image_space(model, brdf_cache[key], reference=reference, resolution=tuple(args.resolution),
                             steps=args.steps, eval_spp=args.eval_spp, loss=loss, seed=args.seed,
                             reference_error=args.reference_error)
    record = result.record
    evaluation = record["evaluation"]
    return {"reference": reference, "model": model, "loss": loss,
            "start": {k: evaluation["brdf_space"][k] for k in ("delta_e_mean", "delta_e_p95")},
            "fit": {k: evaluation["image_space"][k] for k in ("delta_e_mean", "delta_e_p95")},
            "floor": {k: record["noise_floor"][k] for k in ("delta_e_mean", "delta_e_p95")},
            "beats": record["beats_start"], "best_step": record["best_step"],
            "reference_spp": record["reference"]["spp"], "reference_cached": record["reference"]["cached"],
            "seconds": round(time.perf_counter() - begin, 1), "settings": {
                "resolution": list(args.resolution), "steps": args.steps, "eval_spp": args.eval_spp,
                "seed": args.seed, "reference_error": args.reference_error}}


def write_tables(rows: dict, losses, command: str, name: str = "image_losses") -> None:
    import numpy as np

    done = {}
    for row in rows.values():
        done.setdefault(json.dumps([row["reference"], row["model"]], sort_keys=True), {})[row["loss"]] = row
    complete = [by_loss for by_loss in done.values() if all(loss in by_loss for loss in losses)]
    if not complete:
        print("no reference has every loss yet")
        return
    summary = []
    starts = [next(iter(c.values()))["start"] for c in complete]
    floors = [next(iter(c.values()))["floor"] for c in complete]
    summary.append(["BRDF-space start", f"{np.mean([s['delta_e_mean'] for s in starts]):.3f}",
                    f"{np.mean([s['delta_e_p95'] for s in starts]):.2f}", "", ""])
    for loss in losses:
        fits = [c[loss]["fit"] for c in complete]
        wins = sum(1 for c in complete if min(losses, key=lambda k: c[k]["fit"]["delta_e_mean"]) == loss)
        summary.append([f"image space, `{loss}`", f"{np.mean([f['delta_e_mean'] for f in fits]):.3f}",
                        f"{np.mean([f['delta_e_p95'] for f in fits]):.2f}", f"{wins} of {len(complete)}",
                        f"{sum(c[loss]['beats'] for c in complete)} of {len(complete)}"])
    summary.append(["noise floor (two reference renders)", f"{np.mean([f['delta_e_mean'] for f in floors]):.3f}",
                    f"{np.mean([f['delta_e_p95'] for f in floors]):.2f}", "", ""])
    settings = next(iter(complete[0].values()))["settings"]
    note = (f"Over the {len(complete)} (reference, model) pairs of the grid (Cu, Au, Al × Beckmann, GGX × "
            f"α 0.1, 0.3, 0.5 × Blinn-Phong, Torrance–Sparrow: 36 in all) that every loss has finished. "
            f"ΔE2000 against the converged reference, mean over the pairs of each pair's mean and p95; "
            f"'lowest' counts the pairs where that loss gave the lowest mean; 'beats' the pairs where the fit "
            f"beat the start by more than the noise floor. Settings: preview {settings['resolution'][0]}×"
            f"{settings['resolution'][1]}, {settings['steps']} steps, evaluation at {settings['eval_spp']} spp, "
            f"seed {settings['seed']}, converged references to a relative error of "
            f"{settings.get('reference_error', 0.01)}. Times are left out: the rows were run over two sessions at "
            "loads from 1 to 25, and the losses' costs per step differ little.")
    path = timing.write_table(name, ["", "ΔE2000 mean", "ΔE2000 p95", "lowest mean", "beats start"],
                              summary, command=command, note=note)
    print(path.read_text())
    per_row = []
    for c in complete:
        first = next(iter(c.values()))
        ref = first["reference"]
        per_row.append([f"{ref['material']} {ref['distribution']} α {ref['alpha']}", first["model"],
                        f"{first['start']['delta_e_mean']:.2f} / {first['start']['delta_e_p95']:.1f}"]
                       + [f"{c[loss]['fit']['delta_e_mean']:.2f} / {c[loss]['fit']['delta_e_p95']:.1f}"
                          + (" ✓" if c[loss]["beats"] else "") for loss in losses]
                       + [f"{first['floor']['delta_e_mean']:.2f} / {first['floor']['delta_e_p95']:.1f}"])
    timing.write_table(f"{name}_rows", ["reference", "model", "BRDF-space"] + [f"`{loss}`" for loss in losses]
                       + ["noise floor"], per_row, command=command,
                       note="ΔE2000 mean / p95 against the converged reference; ✓: beats the start by more than "
                            "the noise floor's mean.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=Path, nargs="+", required=True,
                        help="JSON lines file the rows are appended to (with --table: every file to read)")
    parser.add_argument("--resolution", type=int, nargs=2, default=(64, 48), metavar=("W", "H"))
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--eval-spp", type=int, default=512)
    parser.add_argument("--reference-error", type=float, default=0.02)
    parser.add_argument("--shard", type=int, nargs=2, default=(0, 1), metavar=("K", "N"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--losses", nargs="+", default=["lab", "lab_linear", "relmse", "l2"])
    parser.add_argument("--table", action="store_true", help="only write the tables from the rows so far")
    parser.add_argument("--name", default="image_losses",
                        help="the tables' names: docs/benchmarks/NAME.md and NAME_rows.md")
    args = parser.parse_args()
    command = "python benchmarks/image_losses.py " + " ".join(
        [f"--resolution {args.resolution[0]} {args.resolution[1]}", f"--steps {args.steps}",
         f"--eval-spp {args.eval_spp}", f"--reference-error {args.reference_error}",
         "--losses " + " ".join(args.losses)] + ([f"--name {args.name}"] if args.name != "image_losses" else []))
    rows = {}
    for path in args.rows:
        rows.update(read_rows(path))
    if not args.table:
        import pbrmodels

        pbrmodels.set_variant("llvm_ad_rgb")
        print(f"{len(rows)} rows already done; {timing.load()}", flush=True)
        brdf_cache = {}
        passes = [[loss for loss in args.losses if loss != "l2"], [loss for loss in args.losses if loss == "l2"]]
        for losses in passes:
            for index, (reference, model) in enumerate(grid()):
                if (index // len(MODELS)) % args.shard[1] != args.shard[0]:
                    continue
                for loss in losses:
                    if row_key(reference, model, loss) in rows:
                        continue
                    row = run_row(reference, model, loss, args, brdf_cache)
                    rows[row_key(reference, model, loss)] = row
                    with args.rows[0].open("a") as handle:
                        handle.write(json.dumps(row) + "\n")
                    print(f"{reference['material']} {reference['distribution']} {reference['alpha']} {model} {loss}: "
                          f"{row['start']['delta_e_mean']:.3f} → {row['fit']['delta_e_mean']:.3f} "
                          f"(floor {row['floor']['delta_e_mean']:.3f}, beats {row['beats']}) {row['seconds']} s; "
                          f"{timing.load()}", flush=True)
    write_tables(rows, args.losses, command, args.name)


if __name__ == "__main__":
    main()
