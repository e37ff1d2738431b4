"""``pbrmodels fit MODEL --reference REF --out FIT.json``: fit an empirical
model to a Mitsuba BSDF.

REF is a ``load_dict`` dictionary as JSON, inline or ``@file.json``. The
result (parameters that load back into the plugin, loss, relative errors,
convergence, timings, versions) is written as JSON; ``--plot`` adds the
lobes in the plane of incidence, ``--verify DIR`` renders both materials
and adds ΔE2000 statistics. The fitting itself is :mod:`pbrmodels.fits`.
"""

from __future__ import annotations

import json
import sys

HELP = "fit Phong / Blinn-Phong / Torrance-Sparrow / Lambert parameters to a Mitsuba BSDF"


def add_arguments(parser):
    parser.add_argument("model", metavar="MODEL",
                        help="lambert, phong, blinnphong or torrance_sparrow")
    parser.add_argument("--reference", required=True, metavar="REF",
                        help='the reference BSDF as load_dict JSON, inline or @file.json, e.g. '
                             '\'{"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, '
                             '"material": "Cu"}\'')
    parser.add_argument("--out", required=True, metavar="FIT.json", help="where to write the result")
    parser.add_argument("--loss", choices=("ngan", "log"), default="ngan",
                        help="cosine-weighted L2 (Ngan et al. 2005, default) or log-compressed "
                             "ln(1 + f cos θ) (Löw et al. 2012)")
    parser.add_argument("--fit-fresnel", choices=("F0", "eta"),
                        help="torrance_sparrow: fit Schlick's F0 or a dielectric eta instead of using "
                             "the reference's own Fresnel term")
    parser.add_argument("--max-theta", type=float, default=80.0, metavar="DEG",
                        help="leave directions beyond this polar angle out of the loss (default 80, "
                             "as Ngan et al.; 90 keeps them all)")
    parser.add_argument("--conserve-energy", action="store_true",
                        help="bound kd + ks <= 1 per channel (kd, ks are always in [0, 1])")
    parser.add_argument("--plot", metavar="LOBES.png", help="plot reference and fit in the plane of incidence")
    parser.add_argument("--verify", metavar="DIR",
                        help="render the material preview with reference and fit into DIR "
                             "(reference.exr, fit.exr, delta_e.png) and add ΔE2000 to the JSON")
    parser.add_argument("--verify-spp", type=int, default=64, metavar="SPP", help="samples per pixel (64)")
    parser.add_argument("--verify-resolution", type=int, nargs=2, default=(256, 192), metavar=("W", "H"),
                        help="preview size (256 192)")
    parser.add_argument("--variant", default="llvm_ad_rgb", help="RGB variant to sample and render in")


def check_has_lobe(bsdf, reference: dict) -> None:
    """:class:`UserError` for a reference without a diffuse or glossy
    reflection lobe (``dielectric``, ``conductor``, ``null``, a pure
    transmitter): its reflection is a Dirac delta, which no empirical lobe
    can be fitted to by sampling ``eval``."""
    import mitsuba as mi

    from pbrmodels.errors import UserError

    lobes = int(mi.BSDFFlags.GlossyReflection) | int(mi.BSDFFlags.DiffuseReflection)
    if not int(bsdf.flags()) & lobes:
        raise UserError(f"reference {reference.get('type')!r} has no glossy lobe to fit (its reflection, if any, "
                        "is a perfect mirror): use a rough BSDF such as roughconductor, roughdielectric "
                        "or roughplastic")


def run(args) -> int:
    import warnings
    from pathlib import Path

    from pbrmodels.fits.cache import enable_jax_compilation_cache
    from pbrmodels import limits
    from pbrmodels.atomic import atomic_path, ensure_writable
    from pbrmodels.errors import UserError
    from pbrmodels.fits.fitting import FitWarning, check_model, fit
    from pbrmodels.fits.reference import load_bsdf, parse_reference

    # -- everything a user can get wrong, before any work ---------------------
    check_model(args.model)
    reference = parse_reference(args.reference)
    enable_jax_compilation_cache()
    args.verify_spp = limits.spp(args.verify_spp, "--verify-spp")
    args.verify_resolution = limits.resolution(args.verify_resolution, "--verify-resolution")
    if args.verify:
        limits.check_render(*args.verify_resolution, args.verify_spp, passes=False)
    if args.fit_fresnel and args.model != "torrance_sparrow":
        raise UserError("--fit-fresnel applies to torrance_sparrow only")
    if not 0.0 < args.max_theta <= 90.0:
        raise UserError(f"--max-theta must be in (0, 90], got {args.max_theta:g}")
    out = ensure_writable(args.out)
    if args.plot:
        ensure_writable(args.plot)
    if args.verify:
        ensure_writable(args.verify, directory=True)
    check_has_lobe(load_bsdf(reference, args.variant), reference)  # unknown plugin types, bad values

    # -- fit ---------------------------------------------------------------------
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FitWarning)
        result = fit(args.model, reference, loss=args.loss, fit_fresnel=args.fit_fresnel,
                     max_theta_deg=args.max_theta, conserve_energy=args.conserve_energy,
                     variant=args.variant)
    for warning in caught:
        if issubclass(warning.category, FitWarning):
            print(f"pbrmodels fit: warning: the fit did not converge in {result['steps']} steps; "
                  "the result is the best found (converged: false)", file=sys.stderr)

    # -- optional plot and image-space verification -------------------------------
    if args.plot:
        from pbrmodels.fits.plots import plot_lobes

        plot_lobes(result, args.plot)
        result["plot"] = str(args.plot)
    if args.verify:
        from pbrmodels.fits.verify import verify

        result["verify"] = verify(reference, result["bsdf"], args.verify,
                                  resolution=tuple(args.verify_resolution), spp=args.verify_spp,
                                  variant=args.variant)
    with atomic_path(out) as tmp:
        Path(tmp).write_text(json.dumps(result, indent=1) + "\n")
    shape = {k: v for k, v in result["params"].items() if k in ("n", "m")}
    print(f"{args.model}: " + ", ".join(f"{k} = {v:.5g}" for k, v in shape.items())
          + (", " if shape else "") + f"loss {result['loss']:.4g} → {out}")
    return 0
